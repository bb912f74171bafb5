"""The viewer benchmark's stand-ins (icub_viewer/stand_ins.py): what runs in the viewer's place."""
import os
import subprocess
import sys
import time

from icub_tools.stand_ins import main, make_idle


def test_make_idle_puts_every_thread_of_a_process_in_sched_idle():
    code = 'import threading, time\nthreading.Thread(target=time.sleep, args=(30,)).start()\ntime.sleep(30)'
    child = subprocess.Popen([sys.executable, '-c', code])
    try:
        time.sleep(0.5)  # its second thread is up
        threads = [int(t) for t in os.listdir(f'/proc/{child.pid}/task')]
        assert len(threads) == 2
        make_idle([child.pid])
        assert [os.sched_getscheduler(tid) for tid in threads] == [os.SCHED_IDLE] * 2
    finally:
        child.kill()
        child.wait()


def test_make_idle_passes_over_a_process_that_is_gone():
    child = subprocess.Popen([sys.executable, '-c', 'pass'])
    child.wait()
    make_idle([child.pid])  # no error: the benchmark's browser processes come and go


def test_an_unknown_stand_in_is_refused_by_name(capsys):
    assert main(['bogus']) == 2
    assert "unknown kind 'bogus'" in capsys.readouterr().err
