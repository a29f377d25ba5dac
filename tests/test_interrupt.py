"""A Ctrl-C whose KeyboardInterrupt a finaliser swallowed is not lost: the flag outlives it."""

from __future__ import annotations

import gc
import os
import signal

import pytest

from piecewise_adaptive import _interrupt, cli


class _Finaliser:
    def __del__(self) -> None:  # SIGINT delivered here: Python prints "Exception ignored" and goes on
        os.kill(os.getpid(), signal.SIGINT)


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")  # the swallowed one, on purpose
def test_a_swallowed_ctrl_c_is_still_seen(monkeypatch: pytest.MonkeyPatch) -> None:
    previous = signal.getsignal(signal.SIGINT)
    try:
        _interrupt.install()
        assert not _interrupt.requested()
        _Finaliser()  # dropped at once: its __del__ raises KeyboardInterrupt, which Python swallows
        gc.collect()
        assert _interrupt.requested()
        with pytest.raises(KeyboardInterrupt):
            _interrupt.check()
        # the command line reports it even when the command itself returned normally
        monkeypatch.setattr(cli, "_parser", _FakeParser)
        assert cli.main([]) == 130
    finally:
        signal.signal(signal.SIGINT, previous)


class _FakeArgs:
    @staticmethod
    def func(_: object) -> int:
        _Finaliser()  # Ctrl-C lands in a finaliser during the command
        gc.collect()
        return 0


class _FakeParser:
    def parse_args(self, argv: object) -> _FakeArgs:
        return _FakeArgs()
