"""Progress bars: on stderr only when it is a terminal and progress is not switched off."""

from __future__ import annotations

import io
import sys

import pytest

from lmict.symbolic.base import progress


class FakeTerminal(io.StringIO):
    """A text stream that says it is a terminal (and, closed, raises like a real one)."""

    def isatty(self) -> bool:
        if self.closed:
            raise ValueError("I/O operation on closed file")
        return True


@pytest.fixture(autouse=True)
def _restore_quiet():
    before = progress.is_quiet()
    progress.set_quiet(False)
    yield
    progress.set_quiet(before)


def test_a_bar_draws_on_a_terminal_and_only_there():
    tty, pipe = FakeTerminal(), io.StringIO()
    with progress.bar(10, "scanning things", stream=tty) as b:
        b.update(10)
    with progress.bar(10, "scanning things", stream=pipe) as b:
        b.update(10)
    assert "scanning things" in tty.getvalue()
    assert pipe.getvalue() == ""


def test_quiet_switches_every_bar_off():
    tty = FakeTerminal()
    progress.set_quiet(True)
    assert not progress.enabled(tty)
    with progress.bar(5, "quiet work", stream=tty) as b:
        b.update(5)
    assert tty.getvalue() == ""
    # one call may still ask for its bar, or refuse it while the rule would draw it
    assert progress.enabled(tty, quiet=False)
    progress.set_quiet(False)
    assert not progress.enabled(tty, quiet=True)


def test_a_closed_stream_is_not_a_terminal():
    s = FakeTerminal()
    s.close()
    assert not progress.enabled(s)


def test_monte_carlo_shows_its_bar_on_a_terminal(cartpole_certified, monkeypatch):
    from lmict.symbolic.evaluate.montecarlo import monte_carlo

    tty = FakeTerminal()
    monkeypatch.setattr(sys, "stderr", tty)
    rep = monte_carlo(cartpole_certified, n=4, t_final=0.05, seed=0)
    assert rep.n_violations == 0
    assert "Monte Carlo 4 x 0.05 s" in tty.getvalue()


def test_the_cli_quiet_flag_silences_the_bars(monkeypatch, tmp_path, capsys):
    from lmict.cli import main
    from lmict.symbolic import controller_for, plants
    from lmict.symbolic.files.savefile import save_design

    d = save_design(controller_for(plants.problem("cartpole")).design, tmp_path / "d.json")
    tty = FakeTerminal()
    monkeypatch.setattr(sys, "stderr", tty)
    assert main(["-q", "verify", "cartpole", "--design", str(d), "-n", "4", "--t-final", "0.05"]) == 0
    assert "Monte Carlo" not in tty.getvalue()
    assert main(["verify", "cartpole", "--design", str(d), "-n", "4", "--t-final", "0.05"]) == 0
    assert "Monte Carlo 4 x 0.05 s" in tty.getvalue()


def test_a_bar_shows_on_a_pseudo_terminal_that_reports_no_size():
    """A bare pty says 0 x 0; tqdm would hide the bar there (nrows -1), so bar() gives it 80 x 24."""
    import os
    import select

    master, slave = os.openpty()
    try:
        with os.fdopen(slave, "w", closefd=False) as tty:
            with progress.bar(3, "on a pty", stream=tty) as b:
                b.update(3)
            tty.flush()
        got = b""
        while b"on a pty" not in got and select.select([master], [], [], 10.0)[0]:   # a guard, not a timing check
            got += os.read(master, 4096)
        assert b"on a pty" in got
    finally:
        os.close(master)
        os.close(slave)
