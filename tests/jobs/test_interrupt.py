"""`jobs.interrupt`: a signal sets a flag inside the block and behaves as before outside it."""

import os
import signal
import threading

import pytest

from scara_view.jobs import StopFlag, stop_on_signals


@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_sets_the_flag_instead_of_ending(sig, status):
    before = signal.getsignal(sig)
    with stop_on_signals() as flag:
        assert not flag()
        os.kill(os.getpid(), sig)
        assert flag() and flag.requested
        assert flag.exit_status == status and flag.signal_name == signal.Signals(sig).name
    assert signal.getsignal(sig) is before  # restored


def test_a_second_signal_stops_at_once():
    with pytest.raises(KeyboardInterrupt), stop_on_signals() as flag:
        os.kill(os.getpid(), signal.SIGINT)
        assert flag()
        os.kill(os.getpid(), signal.SIGINT)


def test_outside_the_main_thread_the_flag_is_set_by_hand():
    seen = {}

    def work():
        with stop_on_signals() as flag:
            seen["before"] = flag()
            flag.set()
            seen["after"] = flag()
            seen["status"] = flag.exit_status

    t = threading.Thread(target=work)
    t.start()
    t.join()
    assert seen == {"before": False, "after": True, "status": 1}


def test_the_first_signal_is_the_one_reported():
    f = StopFlag()
    f.set(signal.SIGTERM)
    f.set(signal.SIGINT)
    assert f.exit_status == 143
