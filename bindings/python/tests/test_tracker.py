"""The tracker from Python: config dicts, BodyModel / Tracker (reset, step, state, status),
bad input raising with the library's message (and the tracker unchanged), map_clip on CMU."""
import ctypes

import numpy as np
import pytest

import physiinter
from physiinter import _native as N

H = 0.89  # near the rest pose's standing pelvis height


def rest_targets(agents=2):
    root = np.zeros((agents, 3), np.float32)
    root[:, 0] = 2.0 * np.arange(agents)
    root[:, 1] = H
    local = np.zeros((agents, 24, 4), np.float32)
    local[..., 3] = 1.0
    return root, local


def test_struct_sizes_are_checked_at_load():
    lib = physiinter.native().lib
    assert N.library_struct_size(lib, N.physiinter_tracker_config, "physiinter_tracker_config_default") \
        == ctypes.sizeof(N.physiinter_tracker_config)
    assert N.library_struct_size(lib, N.physiinter_agent_status, None) == ctypes.sizeof(N.physiinter_agent_status)

    class short_config(ctypes.Structure):  # deliberately wrong: no per-joint gains
        _fields_ = [f for f in N.physiinter_tracker_config._fields_ if f[0] not in ("joint_kp", "joint_kd")]

    with pytest.raises(physiinter.StructSizeError, match="refusing to load"):
        N.check_struct_size(lib, short_config, "physiinter_tracker_config_default")


def test_config_default_and_overrides():
    d = physiinter.tracker_config_default()
    assert 10 <= d["physics_hz"] <= 2000 and 0 < d["root_max_up"] < 1
    assert len(d["joint_kp"]) == 24 and d["joint_kp"][0] == 0 and min(d["joint_kp"][1:]) > 0
    assert isinstance(d["velocity_feedforward"], bool)
    # the whole default dict is accepted back as is
    with physiinter.Tracker(1, config=d) as t:
        assert t.agents == 1
    with pytest.raises(physiinter.InvalidArgumentError, match="root_max_up"):
        physiinter.Tracker(1, config={"root_max_up": 1.5})
    with pytest.raises(physiinter.NonFiniteError, match="physics_hz"):
        physiinter.BodyModel({"physics_hz": float("nan")})
    with pytest.raises(KeyError, match="no_such_gain"):
        physiinter.Tracker(1, config={"no_such_gain": 1.0})
    with pytest.raises(TypeError):
        physiinter.Tracker(1, config=[1, 2])


NEWER_FIELDS = ("part_assist", "part_vertical", "foot_assist_gain", "contact_margin", "ground_lift",
                "ground_contact_hz", "body_contact_hz", "clip_smoothing_frames", "foot_lock_speed",
                "foot_lock_height", "foot_lock_blend_frames", "solver_pgs_iterations",
                "output_from_positions")


def test_config_exposes_the_newer_fields():
    d = physiinter.tracker_config_default()
    assert set(NEWER_FIELDS) <= set(d) and not any(k.startswith("reserved") for k in d)
    assert isinstance(d["output_from_positions"], bool)
    assert isinstance(d["solver_pgs_iterations"], int) and 1 <= d["solver_pgs_iterations"] <= 64
    # in the ranges TrackerConfig::validate accepts (the dict is the library's own defaults)
    assert 0 <= d["part_assist"] <= 1 and 0 <= d["part_vertical"] <= 1
    assert -0.05 <= d["ground_lift"] <= 0.05 and d["ground_contact_hz"] >= 1 and d["body_contact_hz"] >= 1
    assert 0 < d["foot_lock_speed"] <= 100 and 0 < d["foot_lock_height"] <= 1
    # each is passed through: a bad value is refused by name
    for k, v, err in [("foot_lock_speed", float("nan"), physiinter.NonFiniteError),
                      ("part_assist", 1.5, physiinter.InvalidArgumentError),
                      ("ground_lift", 0.2, physiinter.InvalidArgumentError),
                      ("body_contact_hz", 0.0, physiinter.InvalidArgumentError),
                      ("foot_lock_blend_frames", -1.0, physiinter.InvalidArgumentError),
                      ("solver_pgs_iterations", 0, physiinter.InvalidArgumentError)]:
        with pytest.raises(err, match=k):
            physiinter.Tracker(1, config={k: v})
    # output_from_positions goes through as 0/1 and is accepted both ways
    with physiinter.Tracker(1, config={"output_from_positions": False}) as t:
        assert t.agents == 1


def standing_pelvis_height(config):
    """Pelvis height of the rest pose put on the ground (reset at y = 0 lifts it onto the
    simulated ground), read back after one 1 ms tick."""
    with physiinter.Tracker(1, config=config) as t:
        root, local = rest_targets(1)
        t.reset(0, [0.0, 0.0, 0.0], local[0])
        pos, _, _ = t.step(root, local, 0.001)
        return float(pos[0, 0, 1])


def test_ground_lift_reaches_the_simulation():
    d = physiinter.tracker_config_default()
    base = standing_pelvis_height(None)
    lifted = standing_pelvis_height({"ground_lift": d["ground_lift"] + 0.03})
    assert abs(standing_pelvis_height(d) - base) < 1e-6  # the defaults dict is the defaults
    assert abs((lifted - base) - 0.03) < 0.005, (base, lifted)


def test_standing_run_stays_upright_and_deterministic():
    root, local = rest_targets()
    a, b = physiinter.Tracker(2), physiinter.Tracker(2, config=physiinter.tracker_config_default())
    for _ in range(120):
        pa, la, va = a.step(root, local, 1 / 60)
        pb, lb, vb = b.step(root, local, 1 / 60)
    assert pa.shape == (2, 24, 3) and la.shape == (2, 24, 4) and va.shape == (2, 3)
    assert np.array_equal(pa, pb) and np.array_equal(la, lb) and np.array_equal(va, vb)
    assert np.all(pa[:, 15, 1] > 1.4), pa[:, 15, 1]  # heads up
    assert np.allclose(pa[:, 0, 0], [0.0, 2.0], atol=0.05)
    assert np.allclose(np.linalg.norm(la, axis=-1), 1.0, atol=1e-4)
    for agent in (0, 1):
        s = a.status(agent)
        assert s["failures"] == 0 and not s["failed"] and s["mean_error_m"] < 0.05
        assert s["steps"] >= 120 and 0 <= s["mean_assist_up_fraction"] < 1
    a.close()
    b.close()


def test_bad_input_raises_with_the_message_and_changes_nothing():
    t = physiinter.Tracker(2)
    root, local = rest_targets()
    for _ in range(5):
        t.step(root, local, 1 / 60)
    before = t.get_state()
    with pytest.raises(physiinter.InvalidArgumentError, match="dt"):
        t.step(root, local, 0.0)
    with pytest.raises(physiinter.InvalidArgumentError, match="dt"):
        t.step(root, local, 10.0)
    with pytest.raises(physiinter.NonFiniteError, match="dt"):
        t.step(root, local, float("inf"))
    bad = local.copy()
    bad[1, 7, 0] = np.nan
    with pytest.raises(physiinter.NonFiniteError, match="agent 1.*joint 7"):
        t.step(root, bad, 1 / 60)
    bad = local.copy()
    bad[0, 3] = 0
    with pytest.raises(physiinter.InvalidArgumentError, match="zero length"):
        t.step(root, bad, 1 / 60)
    with pytest.raises(physiinter.InvalidArgumentError, match="expected 6"):
        t.step(root[:1], local, 1 / 60)
    with pytest.raises(physiinter.InvalidArgumentError, match="expected 144"):
        t.step_positions(np.zeros((1, 24, 3)), 1 / 60)
    with pytest.raises(physiinter.InvalidArgumentError, match="agent 5 out of range"):
        t.reset(5, root[0], local[0])
    with pytest.raises(physiinter.InvalidArgumentError, match="agent 2 out of range"):
        t.status(2)
    with pytest.raises(physiinter.InvalidArgumentError, match="expected"):
        t.set_state(before[:-1])
    s = before.copy()
    s[10] = np.nan
    with pytest.raises(physiinter.NonFiniteError):
        t.set_state(s)
    with pytest.raises(TypeError):
        t.step("not numbers", local, 1 / 60)
    with pytest.raises(ctypes.ArgumentError):  # a clip handle is not a tracker
        N.native().tracker_agents(ctypes.POINTER(N.physiinter_clip)(), ctypes.byref(ctypes.c_uint32()))
    assert np.array_equal(t.get_state(), before)
    t.step(root, local, 1 / 60)  # still usable
    with pytest.raises(physiinter.InvalidArgumentError, match="agents"):
        physiinter.Tracker(0)
    with pytest.raises(physiinter.InvalidArgumentError, match="agents"):
        physiinter.Tracker(17)
    t.close()
    with pytest.raises(ValueError, match="closed"):
        t.step(root, local, 1 / 60)


def test_state_rollback_and_reset():
    t = physiinter.Tracker(2)
    root, local = rest_targets()
    for _ in range(20):
        t.step(root, local, 1 / 60)
    snap = t.get_state()
    first = t.step(root, local, 1 / 60)[0]
    t.set_state(snap)
    assert np.max(np.abs(t.get_state() - snap)) < 1e-5
    again = t.step(root, local, 1 / 60)[0]
    # close, not bitwise: the solver's warm-start caches are not part of the state
    assert np.max(np.abs(first - again)) < 0.02
    # reset with a velocity, then position targets
    t.reset(0, [0.0, H, 0.0], local[0], root_velocity=[0.5, 0.0, 0.0])
    pos, _, vel = t.step_positions(first, 1 / 60)
    assert np.all(np.isfinite(pos)) and vel[0, 0] > 0.1


def test_map_clip_on_a_cmu_pair(cmu):
    clip = physiinter.Clip.load_bvh([cmu / "20_11.bvh", cmu / "21_11.bvh"])
    out, report = physiinter.map_clip(clip)
    assert out.shape == clip.shape and out.fps == clip.fps
    assert set(report["before"]) >= {"penetration_mm", "skate_cm_s", "pfc"}
    assert set(report["after"]) == set(report["before"])
    assert 0 < report["tracking_error_mm"] < 150
    assert 0 <= report["success_rate"] <= 1
    assert abs(clip.tracking_error_mm(out) - report["tracking_error_mm"]) < 1.0
    p = out.positions()
    assert p.shape == (2, clip.frames, 24, 3) and np.all(np.isfinite(p))
    # feet not below the ground (the simulated ground is y = 0; contact allows a few mm)
    assert p[:, :, [7, 8, 10, 11], 1].min() > -0.03
    with physiinter.BodyModel() as m:
        out2, _ = physiinter.map_clip(clip, {"gain_scale": 1.0}, model=m)
        assert np.array_equal(out2.positions(), p)  # deterministic
    # the per-clip-only fields reach the mapping: no foot locking / no smoothing change the output
    no_lock, _ = physiinter.map_clip(clip, {"foot_lock_speed": 0.0})
    no_smooth, _ = physiinter.map_clip(clip, {"clip_smoothing_frames": 0.0})
    assert not np.array_equal(no_lock.positions(), p) and not np.array_equal(no_smooth.positions(), p)
    with pytest.raises(physiinter.InvalidArgumentError, match="fail_mean_error"):
        physiinter.map_clip(clip, {"fail_mean_error": -1})
    with pytest.raises(physiinter.NonFiniteError, match="foot_lock_speed"):
        physiinter.map_clip(clip, {"foot_lock_speed": float("inf")})
    with pytest.raises(TypeError):
        physiinter.map_clip("clip.bvh")
