"""A long command's stop (dp_hil.cli.common.interruptible): SIGINT raises KeyboardInterrupt in
the block; one that Python had to swallow (raised inside a __del__ or a weakref callback, as
optuna's storage once had it: "Exception ignored in ...") still ends the block, at its next
check or at its end, without a traceback on stderr."""

from __future__ import annotations

import signal

import pytest

from dp_hil.cli.common import interruptible


class _DiesOnSigint:
    """An object whose finalizer receives the signal: its KeyboardInterrupt is unraisable."""

    def __del__(self) -> None:
        signal.raise_signal(signal.SIGINT)


def test_sigint_raises_keyboard_interrupt_in_the_block() -> None:
    with pytest.raises(KeyboardInterrupt), interruptible() as asked:
        signal.raise_signal(signal.SIGINT)
    assert asked.signum == signal.SIGINT


def test_a_swallowed_interrupt_ends_the_block_at_its_check(
    capsys: pytest.CaptureFixture[str],
) -> None:
    went_on = []
    with pytest.raises(KeyboardInterrupt), interruptible() as asked:
        dying = _DiesOnSigint()
        del dying  # the handler's KeyboardInterrupt is raised in __del__ and swallowed there
        went_on.append(True)  # the block goes on ...
        asked.check()  # ... to its next safe point, which raises it again
        went_on.append(False)
    assert went_on == [True]
    assert "Traceback" not in capsys.readouterr().err


def test_a_swallowed_interrupt_ends_the_block_at_its_end_without_a_check() -> None:
    with pytest.raises(KeyboardInterrupt), interruptible():
        dying = _DiesOnSigint()
        del dying


def test_the_handlers_are_restored_after_the_block() -> None:
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    with interruptible():
        pass
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
