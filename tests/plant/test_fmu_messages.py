"""The FMU's logger callback (hilbench.plant.fmu.FmuMessages): what an FMU logs reaches the
one-line error bounded, whatever it logs.  The end-to-end case (a failing step's own message
in the run's error) is tests/plant/test_fmu_plant.py "crashing-step"."""

from __future__ import annotations

from hilbench.plant.fmu import FmuMessages

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4


def _said(*logged: tuple[int, bytes]) -> str:
    m = FmuMessages()
    for status, text in logged:
        m.log(None, b"inst", status, b"cat", text)
    return m.take()


def test_nothing_logged_adds_nothing() -> None:
    assert _said() == ""
    assert _said((OK, b"step done")) == ""  # below warning: not kept


def test_the_last_three_warnings_or_worse_are_kept_in_order() -> None:
    said = _said((WARNING, b"w1"), (ERROR, b"e2"), (OK, b"ok"), (DISCARD, b"d3"), (FATAL, b"f4"))
    assert said == '; the FMU said: "e2" | "d3" | "f4"'


def test_junk_is_one_bounded_line() -> None:
    said = _said((ERROR, b"\xff\xfe bad\nbytes\r\n" + b"x" * 10_000_000))
    assert "\n" not in said and "\r" not in said
    assert said.startswith('; the FMU said: "\ufffd\ufffd bad bytes x')
    assert len(said) < 300 and said.endswith('..."')


def test_a_chatty_fmu_costs_bounded_memory_and_take_forgets() -> None:
    m = FmuMessages()
    for k in range(10_000):
        m.log(None, b"inst", ERROR, b"cat", f"message {k}".encode())
    assert m.take() == '; the FMU said: "message 9997" | "message 9998" | "message 9999"'
    assert m.take() == ""


def test_a_message_that_is_not_bytes_does_not_raise() -> None:
    m = FmuMessages()
    m.log(None, None, ERROR, None, None)  # an FMU passing NULL
    m.log(None, None, "junk", None, b"x")  # type: ignore[arg-type]  # status not an int
    assert m.take() in ('; the FMU said: "None"', "")
