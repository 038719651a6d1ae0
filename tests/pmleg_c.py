"""The tests' name for the binding of the generated C (derive/binding.py, part of
the product): built from the output folder's manifest.json, compiled with the
strict flags and a batch shim, called through ctypes over whole arrays.

Used by the tests, the verification of `make generate` and the benchmark, which
import these names from here.
"""

from derive.binding import (BUILD, D3, E_INPUT, E_NOCONVERGE, E_SINGULAR, E_UNREACHABLE, F3, F32_EXTRA, OK, ROOT,
                            STRICT, PmlegC, batch_source, compile_shared, finish_compile, manifest,
                            robot_class, start_compile, start_library, struct_class)

__all__ = ["BUILD", "D3", "E_INPUT", "E_NOCONVERGE", "E_SINGULAR", "E_UNREACHABLE", "F3", "F32_EXTRA", "OK", "ROOT",
           "STRICT", "PmlegC", "batch_source", "compile_shared", "finish_compile", "manifest", "robot_class",
           "start_compile", "start_library", "struct_class"]
