"""Progress bars: shown on a terminal only, never in CI, a pipe or with --quiet; rows written
while a bar is open still reach their stream whole."""

import io
import sys

import pytest

from verify.core import progress


class _Tty(io.StringIO):
    def isatty(self):
        return True


@pytest.fixture
def terminal_env(monkeypatch):
    for var in ("CI", "VERIFY_NO_PROGRESS"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("TERM", "xterm")


def test_enabled_only_on_a_terminal_outside_ci(terminal_env, monkeypatch):
    assert progress.enabled(stream=_Tty())
    assert not progress.enabled(stream=io.StringIO())  # a pipe or a file
    assert not progress.enabled(quiet=True, stream=_Tty())
    monkeypatch.setenv("CI", "true")
    assert not progress.enabled(stream=_Tty())
    monkeypatch.setenv("CI", "0")
    assert progress.enabled(stream=_Tty())
    monkeypatch.setenv("TERM", "dumb")
    assert not progress.enabled(stream=_Tty())


def test_no_bar_writes_nothing(capsys):
    with progress.bar(3, "claims", show=False) as b:
        b.advance("a")
        progress.note("searching rho = 1e6")
        progress.write("row\n", sys.stdout)
    captured = capsys.readouterr()
    assert captured.out == "row\n" and captured.err == ""


def test_a_bar_counts_and_keeps_rows_whole(capsys):
    with progress.bar(2, "claims", show=True, unit="claim") as b:
        b.advance("first")
        progress.note("inner loop")
        progress.write("a table row\n", sys.stdout)
        b.advance("second")
    captured = capsys.readouterr()
    assert captured.out == "a table row\n"  # the bar never goes to standard output
    assert "claims" in captured.err and "1/2" in captured.err
    assert progress._STACK == []  # closed


def test_cli_is_quiet_off_a_terminal(capsys):
    from verify import cli

    code = cli.main(["run", "--graph", "paper-N3", "--rho", "4", "--claims", "are.P"])
    captured = capsys.readouterr()
    assert code == 0
    assert "\r" not in captured.err and "claims" not in captured.err  # no bar in a pipe
    assert "are.P" in captured.out


def test_blas_thread_limit_from_the_environment(monkeypatch):
    from verify.core import threads
    from verify.core.errors import InputError

    monkeypatch.delenv(threads.ENV, raising=False)
    assert threads.blas_thread_limit() == 1
    monkeypatch.setenv(threads.ENV, "all")
    assert threads.blas_thread_limit() is None
    monkeypatch.setenv(threads.ENV, "2")
    assert threads.blas_thread_limit() == 2
    for bad in ("0", "-1", "many"):
        monkeypatch.setenv(threads.ENV, bad)
        with pytest.raises(InputError, match=threads.ENV):
            threads.blas_thread_limit()


def test_the_limit_applies_inside_and_is_restored(monkeypatch):
    from threadpoolctl import threadpool_info

    from verify.core import threads

    # the tests themselves run under one thread (conftest), so ask for two here: the limit
    # must be what the variable says inside, and the outer one again after
    monkeypatch.setenv(threads.ENV, "2")
    before = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
    with threads.limited_blas():
        inside = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
    after = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
    # (a BLAS built single-threaded stays at 1; every other one takes the limit)
    assert inside and set(inside) <= {1, 2} and 2 in inside and before != inside
    assert after == before


def test_a_bad_thread_setting_is_one_error_line(monkeypatch, capsys):
    from verify import cli
    from verify.core import threads

    monkeypatch.setenv(threads.ENV, "zero")
    assert cli.main(["list"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: VERIFY_BLAS_THREADS: ") and len(err.splitlines()) == 1
