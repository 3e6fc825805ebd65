"""Workers: results reach signals connected after ``run_task`` returns; Cancel."""

import time

from app.worker import run_task
from pipeline.errors import CancelledError


def _fast(x, *, progress, cancelled):
    progress("fast", 1.0)
    return x * 2


def _slow(*, progress, cancelled):
    for i in range(200):
        if cancelled():
            raise CancelledError("stopped")
        progress("slow", i / 200)
        time.sleep(0.01)
    return "finished"


def _broken(*, progress, cancelled):
    raise ValueError("bad value 7")


def test_fast_result_reaches_a_late_connection(qtbot):
    task = run_task(_fast, 21)
    with qtbot.waitSignal(task.finished, timeout=5000) as blocker:
        pass  # connected after run_task returned
    assert blocker.args == [42]


def test_cancel_stops_the_job(qtbot):
    task = run_task(_slow)
    with qtbot.waitSignal(task.progress, timeout=5000):
        pass
    with qtbot.waitSignal(task.cancelledDone, timeout=5000):
        task.cancel()
    assert task.done.wait(1)


def test_cancel_before_start_never_runs(qtbot):
    task = run_task(_slow)
    task.cancel()
    with qtbot.waitSignal(task.cancelledDone, timeout=5000):
        pass
    assert task.done.is_set()


def test_errors_arrive_as_failed(qtbot):
    task = run_task(_broken)
    with qtbot.waitSignal(task.failed, timeout=5000) as blocker:
        pass
    assert "bad value 7" in str(blocker.args[0])
