"""The trace recorder keeps every tick exactly, however far its buffers had to grow."""

import numpy as np
import pytest

from lad.triad.trace import TICK_FIELDS, TraceRecorder


def _tick(rng, batch):
    values = {}
    for name, (dtype, shape) in TICK_FIELDS.items():
        value = rng.normal(size=(batch, *shape)) * 5
        values[name] = value.astype(dtype) if dtype is not np.float32 else value  # scans arrive as float64
    values["assistant"] = values["assistant"][:, 0]  # (B,) is accepted for a one-element field
    return values


@pytest.mark.parametrize("record_scans", [True, False])
def test_recorded_ticks_survive_growth_exactly(record_scans):
    rng = np.random.default_rng(0)
    batch, ticks = 3, 150  # grows 2 -> 4 -> ... -> 256
    recorder = TraceRecorder(batch, record_scans=record_scans, capacity=2)
    recorded = [_tick(rng, batch) for _ in range(ticks)]
    for t, values in enumerate(recorded):
        recorder.record(0.1 * t, **values)
    trace = recorder.finish(dt=0.1, course="c", track=(1, 2), drivers=("a",) * batch, assistants=("n",) * batch,
                            finish_time=np.full(batch, np.nan))
    assert trace.n_ticks == ticks
    np.testing.assert_array_equal(trace.time, 0.1 * np.arange(ticks))
    for name, (dtype, shape) in TICK_FIELDS.items():
        array = getattr(trace, name)
        assert array.dtype == dtype and array.shape == (ticks, batch, *shape)
        if name == "scan" and not record_scans:
            assert np.isnan(array).all()
            continue
        expected = np.stack([np.reshape(v[name], (batch, *shape)) for v in recorded]).astype(dtype)
        np.testing.assert_array_equal(array, expected, err_msg=name)


def test_a_tick_without_a_field_is_refused():
    recorder = TraceRecorder(1)
    values = _tick(np.random.default_rng(1), 1)
    del values["gaze"]
    with pytest.raises(ValueError, match="gaze"):
        recorder.record(0.0, **values)
    assert recorder.n_ticks == 0
