"""The fake board behaves like Quanser's HIL API, not like what flexlab expects of it."""

from array import array

import numpy as np
import pytest


@pytest.fixture
def hw(fake_quanser):
    fake_quanser.install(lab="rotary-flexible-link", seed=1)
    import quanser.hardware

    return quanser.hardware


def test_buffers_go_through_from_buffer(hw, fake_quanser):
    card = hw.HIL("q2_usb", "0")
    with pytest.raises(TypeError, match="a bytes-like object is required, not 'list'"):
        card.write_analog([0], 1, [0.0])
    # Quanser's own examples pass channels as array('i'): the same bytes as uint32
    card.write_analog(array("i", [0]), 1, array("d", [1.0]))
    assert fake_quanser.current().violations == []
    # a float64 array of channels is read byte for byte: 1.0 is 0x3FF0000000000000,
    # whose low 32 bits are 0, so "channel 1.0" silently addresses channel 0
    card.write_analog(np.array([1.0]), 1, np.array([2.5]))
    assert fake_quanser.current().motor_writes[-1][1:] == (0, 2.5)
    assert "a buffer of 'd' items passed where the C side reads t_uint32" in \
        fake_quanser.current().violations[0]
    with pytest.raises(hw.FakeMemoryError, match="would access 2 t_double items in a buffer of 1"):
        card.write_analog(np.array([0, 1], dtype=np.uint32), 2, np.array([0.0]))
    card.close()


def test_errors_carry_a_negative_code_and_the_message_is_separate(hw):
    with pytest.raises(hw.HILError) as err:
        hw.HIL("q2_usb", "7")
    assert str(err.value) == "-108" and err.value.error_code == -108
    assert err.value.get_error_message().startswith("An operating system specific kernel-level")
    with pytest.raises(hw.HILError) as err:
        hw.HIL("q4_usb", "0")
    assert err.value.error_code == -179
    card = hw.HIL("q2_usb", "0")
    with pytest.raises(hw.HILError) as err:
        hw.HIL("q2_usb", "0")
    assert err.value.error_code == -109  # in use
    with pytest.raises(hw.HILError) as err:
        card.write_analog(np.array([2], dtype=np.uint32), 1, np.array([0.0]))
    assert err.value.error_code == -133  # a Q2-USB has analog outputs 0 and 1
    with pytest.raises(hw.HILError) as err:
        card.set_analog_output_ranges(np.array([0], dtype=np.uint32), 1, np.array([-5.0]),
                                      np.array([5.0]))
    assert err.value.error_code == -398  # the Q2-USB's outputs are +-10 V only
    card.close()


def test_watchdog_expiry_forces_the_expiration_state_and_locks_writes_until_cleared(hw,
                                                                                     fake_quanser):
    bench = fake_quanser.current()
    card = hw.HIL("q2_usb", "0")
    ch = np.array([0], dtype=np.uint32)
    card.watchdog_set_analog_expiration_state(ch, 1, np.array([0.0]))
    with pytest.raises(hw.HILError) as err:
        card.watchdog_set_analog_expiration_state(ch, 1, np.array([1.0]))
    assert err.value.error_code == -601
    card.watchdog_start(0.05)
    card.write_analog(ch, 1, np.array([3.0]))
    bench.spend(0.049)
    assert card.watchdog_reload() is True
    bench.spend(0.051)
    assert card.watchdog_reload() is False and card.watchdog_is_expired() is True
    with pytest.raises(hw.HILError) as err:
        card.write_analog(ch, 1, np.array([3.0]))
    assert err.value.error_code == -63
    card.watchdog_clear()
    card.write_analog(ch, 1, np.array([0.0]))
    card.watchdog_stop()
    card.close()


def test_task_read_blocks_on_the_board_clock_and_overflows_when_left_behind(hw, fake_quanser):
    bench = fake_quanser.current()
    card = hw.HIL("q2_usb", "0")
    enc = np.array([0], dtype=np.uint32)
    task = card.task_create_reader(10, None, 0, enc, 1, None, 0, None, 0)
    with pytest.raises(hw.HILError) as err:
        card.task_start(task, 5, 1000.0, card.INFINITE)
    assert err.value.error_code == -144  # no hardware clock 5 on a Q2-USB
    with pytest.raises(hw.HILError) as err:
        card.task_start(task, hw.Clock.HARDWARE_CLOCK_0, 1e6, card.INFINITE)
    assert err.value.error_code == -150
    card.task_start(task, hw.Clock.HARDWARE_CLOCK_0, 1000.0, card.INFINITE)
    counts = np.zeros(1, dtype=np.int32)
    t0 = bench.now()
    assert card.task_read(task, 1, None, counts, None, None) == 1
    assert card.task_read(task, 1, None, counts, None, None) == 1
    assert bench.now() - t0 == pytest.approx(1e-3, abs=1e-4)  # waited for the next tick
    with pytest.raises(hw.HILError) as err:
        card.task_read(task, 11, None, np.zeros(11, dtype=np.int32), None, None)
    assert err.value.error_code == -159
    bench.spend(0.012)  # 12 samples pile up in a 10-sample buffer
    with pytest.raises(hw.HILError) as err:
        card.task_read(task, 1, None, counts, None, None)
    assert err.value.error_code == -111
    card.task_stop(task)
    card.task_delete(task)
    card.close()
