"""Generation over the ABI: blocking with progress and cancel, jobs, reports, bad requests."""
import threading
import time

import numpy as np
import pytest

import physiinter


def test_generate_with_progress(generator):
    seen = []
    clip, rep = generator.generate("two people shake hands", seconds=2.0, seed=3, physics=False,
                                   progress=seen.append, report=True)
    assert clip.persons == 2 and clip.frames == 60 and clip.fps == pytest.approx(30.0)
    pos = clip.positions()
    assert pos.shape == (2, 60, 24, 3) and np.isfinite(pos).all()
    denoise = [p for p in seen if p.stage == "denoise"]
    assert denoise and denoise[-1].step == denoise[-1].total_steps == rep["steps"]
    fr = [p.fraction for p in seen]
    assert fr == sorted(fr) and 0.0 <= fr[0] and fr[-1] <= 1.0
    assert rep["frames"] == 60 and rep["persons"] == 2


def test_seed_determinism(generator):
    a = generator.generate("two people hug", frames=32, seed=7, physics=False).positions()
    b = generator.generate("two people hug", frames=32, seed=7, physics=False).positions()
    c = generator.generate("two people hug", frames=32, seed=8, physics=False).positions()
    assert np.array_equal(a, b) and np.abs(a - c).max() > 1e-3


def test_cancel_from_callback_and_exceptions_propagate(generator):
    with pytest.raises(physiinter.CancelledError):
        generator.generate("a", frames=32, physics=False, progress=lambda p: p.step < 2)

    class Boom(Exception):
        pass

    def bad(p):
        raise Boom("from the callback")

    with pytest.raises(Boom):
        generator.generate("a", frames=32, physics=False, progress=bad)
    # still usable afterwards
    assert generator.generate("a", frames=32, physics=False).frames == 32


def test_bad_requests_raise(generator):
    with pytest.raises(physiinter.InvalidArgumentError):
        generator.generate("   ", frames=32, physics=False)
    with pytest.raises(TypeError):
        generator.generate(123)
    with pytest.raises(TypeError):
        generator.generate("x", seconds="5")
    with pytest.raises(TypeError):
        generator.generate("x", frames=2.5)
    with pytest.raises(ValueError):
        generator.generate("x", seed=-1)
    with pytest.raises(physiinter.PhysiInterError):
        generator.generate("x", frames=10 ** 7, physics=False)


def test_job_poll_wait_and_cancel(generator):
    job = generator.submit("two people dance", frames=64, seed=1, physics=False)
    clip = job.wait()
    assert clip.frames == 64 and job.finished
    with pytest.raises(physiinter.PhysiInterError):
        job.take()  # taken once
    job.close()
    job = generator.submit("two people dance", seconds=10.0, steps=50, physics=False)
    job.cancel()
    deadline = time.time() + 30
    while not job.finished and time.time() < deadline:
        time.sleep(0.01)
    with pytest.raises(physiinter.CancelledError):
        job.take()
    job.close()


def test_parallel_generation_threads(generator):
    out = {}

    def run(seed):
        out[seed] = generator.generate("two people wave", frames=32, seed=seed, physics=False).positions()

    ts = [threading.Thread(target=run, args=(s,)) for s in (1, 2)]
    [t.start() for t in ts]
    [t.join() for t in ts]
    assert set(out) == {1, 2} and np.abs(out[1] - out[2]).max() > 1e-3


def test_bad_bundle_is_a_model_error(tmp_path):
    from conftest import ort_library
    with pytest.raises(physiinter.ModelError):
        physiinter.Generator(tmp_path, ort_library=ort_library())


def test_generate_with_physics(generator):
    stages = []
    clip, rep = generator.generate("two people shake hands", frames=32, seed=2, physics=True,
                                   progress=lambda p: stages.append(p.stage), report=True)
    assert rep["physics"] is True and "physics" in stages
    assert clip.shape == (2, 32) and clip.metrics()["penetration_mm"] >= 0.0


def test_keep_model_height_and_jitter(generator):
    kw = dict(frames=40, seed=4, physics=False, report=True)
    own, own_rep = generator.generate("two people walk", keep_model_height=True, keep_model_jitter=True, **kw)
    ground, ground_rep = generator.generate("two people walk", keep_model_jitter=True, **kw)
    assert own_rep["ground_shift_mm"] == [0.0, 0.0]
    shift = np.array(ground_rep["ground_shift_mm"]) / 1e3
    assert np.all(shift != 0.0)
    # Grounding moves each person straight up or down by its reported shift.
    d = ground.positions() - own.positions()
    assert np.abs(d[..., [0, 2]]).max() < 1e-5
    assert np.allclose(d[..., 1], shift[:, None, None], atol=1e-5)
    # The default also smooths: a different clip with less jerk.
    default, rep = generator.generate("two people walk", **kw)
    assert not np.array_equal(default.positions(), ground.positions())
    assert rep["after"]["jerk"] < ground_rep["after"]["jerk"]
    with pytest.raises(TypeError, match="keep_model_heigth"):
        generator.submit("two people walk", keep_model_heigth=True)
