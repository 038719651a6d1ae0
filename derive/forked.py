"""Work in a forked process beside the main one: make generate draws the figures and
writes the report so (derive/generation.py), and tests/verification.py runs the
dynamics' checks so."""

from __future__ import annotations

import gc


class Forked:
    """``work(*args)`` in a forked process (beside the main one, on the other core):
    ``wait()`` returns its result or raises its error here (a RuntimeError naming
    ``what``, by default the work's name); ``stop()`` ends it."""

    def __init__(self, work, *args, what: str | None = None):
        import multiprocessing
        self.what = what or work.__name__.strip("_")
        ctx = multiprocessing.get_context("fork")
        self.receive, send = ctx.Pipe(duplex=False)

        def child():
            import traceback
            try:
                send.send(("ok", work(*args)))
            except BaseException as exc:               # noqa: BLE001 (reported to the parent)
                send.send(("error", f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}"))
            finally:
                send.close()
        self.proc = ctx.Process(target=child, daemon=True)
        gc.freeze()          # the child's garbage collector leaves what both share alone: fewer pages copied
        self.proc.start()
        gc.unfreeze()
        send.close()

    def wait(self):
        try:
            kind, value = self.receive.recv()
        except EOFError:
            kind, value = "error", f"its process died (exit code {self.proc.exitcode})"
        self.proc.join()
        if kind != "ok":
            raise RuntimeError(f"{self.what}: {value}")
        return value

    def stop(self) -> None:
        if self.proc.is_alive():
            self.proc.terminate()
        self.proc.join()
