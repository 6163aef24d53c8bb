"""The seams of labrig.protocols fit the classes that stand behind them."""
import numpy as np

from labrig.protocols import PulseListenerSource, SceneSource, SerialPort, TrackingSource, TriggerSource
from labrig.triggerbox.client import TriggerBox


def test_the_triggerbox_is_a_trigger_source_and_its_port_a_serial_port():
    with TriggerBox.open("sim") as box:
        assert isinstance(box, TriggerSource)
        assert isinstance(box._link.port, SerialPort)
        assert isinstance(box.emulator, PulseListenerSource)


def test_the_simulator_is_a_scene_and_tracking_sources_fit(tmp_path):
    from labrig.sim.rig import SimRig
    from labrig.track.source import CallableSource, as_source
    rig = SimRig(seed=0, n_frames=4, width=96, height=64)
    assert isinstance(rig, SceneSource)
    src = as_source(rig)
    assert isinstance(src, TrackingSource) and isinstance(src, CallableSource)
    assert as_source(src) is src
    crop = src.crop(0, 1, 0, 0, 8, 6)
    assert crop.shape == (6, 8, 3) and crop.dtype == np.uint8


def test_an_object_missing_a_method_is_not_a_trigger_source():
    class NoPulses:
        rate_hz = 1.0
        connected = True

        def query(self): ...
        def set_rate(self, hz): ...
        def reset(self): ...
        def stop(self): ...
        def sample_clock(self): ...
    assert not isinstance(NoPulses(), TriggerSource)
