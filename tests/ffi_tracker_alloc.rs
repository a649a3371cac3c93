//! The tracker's C ABI ticks without heap allocation: a counting global allocator (this test
//! binary only) watches `physiinter_tracker_step_*` / `_get_state` / `_set_state` / `_status`,
//! and compares them with the same ticks run on a `World` directly. Both sides must allocate
//! nothing in any tick, from the first (all memory is allocated at creation, see
//! tests/tracker_alloc.rs).

mod common;

use common::counted;
use physiinter::ffi::status::PHYSIINTER_OK;
use physiinter::ffi::tracker::*;
use physiinter::tracker::{BodyModel, PoseOut, Targets, TrackerConfig, World, POSITION_FLOATS, ROTATION_FLOATS};

#[global_allocator]
static GLOBAL: common::Counting = common::Counting;

/// Targets of tick `t` for `n` agents: rest pose with bending knees, 0.6 m apart.
fn targets(t: usize, n: usize, h: f32, root: &mut [f32], local: &mut [f32]) {
    for a in 0..n {
        root[3 * a..3 * a + 3].copy_from_slice(&[0.6 * a as f32, h, 0.0]);
        for j in 0..24 {
            let b = a * ROTATION_FLOATS + 4 * j;
            local[b..b + 4].copy_from_slice(&[0.0, 0.0, 0.0, 1.0]);
        }
        let ang = 0.3 * (t as f32 * 0.1).sin();
        for j in [4usize, 5] {
            let b = a * ROTATION_FLOATS + 4 * j;
            local[b..b + 4].copy_from_slice(&[(ang / 2.0).sin(), 0.0, 0.0, (ang / 2.0).cos()]);
        }
    }
}

// Release builds only: rapier's debug assertions allocate; scripts/test.sh runs it with
// `--release`.
#[test]
#[cfg_attr(debug_assertions, ignore = "rapier's debug assertions allocate: run with --release")]
fn c_abi_ticks_without_heap_allocation() {
    let n = 2;
    let cfg = TrackerConfig::default();
    let model = BodyModel::standard(&cfg).unwrap();
    let h = model.skeleton().rest_root_height;
    let mut world = World::new(&model, &cfg, n).unwrap();
    let mut model_h: *const physiinter_body_model = std::ptr::null();
    let mut tracker: *mut physiinter_tracker = std::ptr::null_mut();
    unsafe {
        assert_eq!(physiinter_body_model_new(std::ptr::null(), &mut model_h), PHYSIINTER_OK);
        assert_eq!(physiinter_tracker_new(model_h, std::ptr::null(), n as u32, &mut tracker), PHYSIINTER_OK);
    }
    let (mut root, mut local) = (vec![0.0f32; 3 * n], vec![0.0f32; ROTATION_FLOATS * n]);
    let (mut pos, mut ol, mut vel) = (vec![0.0f32; POSITION_FLOATS * n], vec![0.0f32; ROTATION_FLOATS * n], vec![0.0f32; 3 * n]);
    let (mut pos2, mut ol2, mut vel2) = (pos.clone(), ol.clone(), vel.clone());
    let mut state = vec![0.0f32; world.state_len()];
    let mut state2 = state.clone();
    let mut status = physiinter_agent_status { struct_size: std::mem::size_of::<physiinter_agent_status>() as u32, ..Default::default() };
    let dt = 1.0 / 60.0;
    let (mut direct, mut ffi) = (0usize, 0usize);
    for tick in 0..300 {
        targets(tick, n, h, &mut root, &mut local);
        let joints_in: Vec<f32> = pos.clone(); // position targets: last tick's pose (outside the count)
        let ((), a) = counted(|| {
            let mut out = PoseOut { positions: &mut pos, local: &mut ol, root_velocity: &mut vel };
            if tick % 3 == 2 {
                world.step(&Targets::Positions { joints: &joints_in }, dt, &mut out).unwrap();
            } else {
                world.step(&Targets::Rotations { root: &root, local: &local }, dt, &mut out).unwrap();
            }
            if tick % 25 == 0 {
                world.get_state(&mut state).unwrap();
                world.set_state(&state).unwrap();
            }
            world.status(1).unwrap();
        });
        let joints_in2: Vec<f32> = pos2.clone();
        let ((), b) = counted(|| unsafe {
            let st = if tick % 3 == 2 {
                physiinter_tracker_step_positions(
                    tracker, joints_in2.as_ptr(), joints_in2.len(), dt, pos2.as_mut_ptr(), pos2.len(),
                    ol2.as_mut_ptr(), ol2.len(), vel2.as_mut_ptr(), vel2.len(),
                )
            } else {
                physiinter_tracker_step_rotations(
                    tracker, root.as_ptr(), root.len(), local.as_ptr(), local.len(), dt, pos2.as_mut_ptr(),
                    pos2.len(), ol2.as_mut_ptr(), ol2.len(), vel2.as_mut_ptr(), vel2.len(),
                )
            };
            assert_eq!(st, PHYSIINTER_OK);
            if tick % 25 == 0 {
                let mut w = 0usize;
                assert_eq!(physiinter_tracker_get_state(tracker, state2.as_mut_ptr(), state2.len(), &mut w), PHYSIINTER_OK);
                assert_eq!(physiinter_tracker_set_state(tracker, state2.as_ptr(), state2.len()), PHYSIINTER_OK);
            }
            assert_eq!(physiinter_tracker_status(tracker, 1, &mut status), PHYSIINTER_OK);
        });
        // Same simulation on both sides (the C ABI is conversion only) ...
        assert_eq!(pos, pos2, "tick {tick}: the C ABI changed the simulation");
        assert_eq!(ol, ol2);
        // ... and no allocation on either side.
        direct += a;
        ffi += b;
    }
    assert_eq!((direct, ffi), (0, 0), "300 ticks: World directly {direct} allocations, through the C ABI {ffi}");
    unsafe {
        physiinter_tracker_free(tracker);
        physiinter_body_model_free(model_h);
    }
}
