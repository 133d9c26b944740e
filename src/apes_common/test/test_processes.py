"""Children stopped as Ctrl-C stops them (apes_common.processes.interrupt)."""

import signal
import subprocess
import sys

from apes_common.processes import interrupt


def child(code: str) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    return proc


def test_a_child_that_handles_sigint_ends_by_it():
    handler = "import signal, sys, time\nsignal.signal(signal.SIGINT, lambda *a: sys.exit(3))\n"
    proc = child(handler + "print('ready', flush=True)\ntime.sleep(60)")
    assert interrupt(proc, timeout_s=10.0) == 3  # its own handler ran: SIGINT, not a kill


def test_a_child_that_ignores_sigint_is_killed_after_the_timeout():
    proc = child(
        "import signal, time\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\nprint('ready', flush=True)\ntime.sleep(60)"
    )
    assert interrupt(proc, timeout_s=0.5) == -signal.SIGKILL
    assert interrupt(proc) == -signal.SIGKILL  # an ended child: its status again, nothing sent
