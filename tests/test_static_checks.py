"""The checkers of make static and make firmware can fail (their logic, on toy input)."""

from tests import firmware, static_checks


def test_cycle_detection():
    assert static_checks.cycles({"a": {"b"}, "b": {"c"}}) == []
    assert static_checks.cycles({"a": {"b"}, "b": {"a"}})
    assert static_checks.cycles({"f": {"f"}})


def test_forbidden_symbols():
    for bad in ("__aeabi_dmul", "__aeabi_f2d", "sin", "atan2", "sqrt", "malloc", "free", "_sbrk"):
        assert firmware.FORBIDDEN.match(bad), bad
    for fine in ("sinf", "atan2f", "sqrtf", "fmaxf", "memset", "__aeabi_fmul"):
        assert not firmware.FORBIDDEN.match(fine), fine


def test_worst_stack_follows_the_call_graph():
    b = {"frames": {"a": (100, "static"), "b": (300, "static"), "c": (50, "static")},
         "edges": {"a": {"b", "c"}}}
    assert firmware.worst_stack(b, "a") == (400, False)
    b["edges"]["b"] = {"a"}
    assert firmware.worst_stack(b, "a")[1] is True
