//! `physiinter bench`: speed measurements (the tracker's per-tick cost at 60 Hz).

use std::time::Instant;

use clap::{Args as ClapArgs, Subcommand};
use glam::{Quat, Vec3};
use physiinter::skeleton::{joint, NUM_JOINTS};
use physiinter::tracker::{BodyModel, PoseOut, Targets, TrackerConfig, World, POSITION_FLOATS, ROTATION_FLOATS};
use physiinter::Result;

/// Arguments of `physiinter bench`.
#[derive(ClapArgs)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(Subcommand)]
enum What {
    /// Generator: model load, text encoding, ms per denoising step, a 10 s two-person clip,
    /// peak memory, and one InterGen-sized denoiser step for the ratio.
    Generate(super::generate::BenchArgs),
    /// Per-tick cost of the physical-mapping tracker at 60 Hz on one thread.
    Tracker(TrackerArgs),
}

#[derive(ClapArgs)]
struct TrackerArgs {
    /// Number of simulated people.
    #[arg(long, default_value_t = 2)]
    agents: usize,
    /// Ticks measured (after 120 warm-up ticks).
    #[arg(long, default_value_t = 1200)]
    ticks: usize,
    /// Override the solver iterations (default: the config's).
    #[arg(long)]
    iterations: Option<usize>,
    /// Override the Gauss–Seidel passes per solver iteration (default: the config's).
    #[arg(long)]
    pgs_iterations: Option<usize>,
    /// Override the physics rate in Hz (default: the config's).
    #[arg(long)]
    physics_hz: Option<f32>,
    #[command(flatten)]
    config: super::map::ConfigArgs,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// Run `physiinter bench`.
pub fn run(args: Args) -> Result<()> {
    match args.what {
        What::Generate(a) => super::generate::bench(a),
        What::Tracker(a) => tracker(a),
    }
}

/// Synthetic interaction: agents in a ring facing the centre, 0.9 m apart, swinging arms and
/// bending knees.
pub(crate) fn synthetic_targets(model: &BodyModel, agents: usize, t: f32, root: &mut [f32], local: &mut [f32]) {
    let h = model.skeleton().rest_root_height;
    for a in 0..agents {
        let ang = std::f32::consts::TAU * a as f32 / agents as f32;
        let rad = if agents == 1 { 0.0 } else { 0.45 / (std::f32::consts::PI / agents as f32).sin().max(0.5) };
        let pos = Vec3::new(rad * ang.cos(), 0.0, rad * ang.sin());
        let facing = (-pos).normalize_or(Vec3::Z);
        let yaw = facing.x.atan2(facing.z);
        let ph = t * 2.0 + a as f32;
        let bend = 0.25 * (1.0 - ph.cos());
        let mut q = [Quat::IDENTITY; NUM_JOINTS];
        q[0] = Quat::from_rotation_y(yaw);
        q[joint::LEFT_HIP] = Quat::from_rotation_x(-bend);
        q[joint::RIGHT_HIP] = Quat::from_rotation_x(-bend);
        q[joint::LEFT_KNEE] = Quat::from_rotation_x(2.0 * bend);
        q[joint::RIGHT_KNEE] = Quat::from_rotation_x(2.0 * bend);
        q[joint::LEFT_ANKLE] = Quat::from_rotation_x(-bend);
        q[joint::RIGHT_ANKLE] = Quat::from_rotation_x(-bend);
        q[joint::LEFT_SHOULDER] = Quat::from_rotation_z(-1.2) * Quat::from_rotation_y(-0.8 * (ph * 1.3).sin() - 0.6);
        q[joint::RIGHT_SHOULDER] = Quat::from_rotation_z(1.2) * Quat::from_rotation_y(0.8 * (ph * 1.3).cos() + 0.6);
        q[joint::LEFT_ELBOW] = Quat::from_rotation_y(-0.6);
        q[joint::RIGHT_ELBOW] = Quat::from_rotation_y(0.6);
        let drop = 0.9192 * (1.0 - (2.0 * bend).cos()) * 0.45;
        root[3 * a..3 * a + 3].copy_from_slice(&[pos.x, h - drop, pos.z]);
        for (j, r) in q.iter().enumerate() {
            local[a * ROTATION_FLOATS + 4 * j..a * ROTATION_FLOATS + 4 * j + 4].copy_from_slice(&r.to_array());
        }
    }
}

/// Per-tick timings of `n` agents on the synthetic interaction at 60 Hz ticks.
pub(crate) struct TickStats {
    /// Milliseconds per tick, in tick order (after warm-up).
    pub times: Vec<f64>,
    /// Largest mean joint error of any agent, m.
    pub max_err: f32,
    /// Sum of the agents' mean joint errors over the ticks, m.
    pub sum_err: f64,
    /// Failures over the ticks.
    pub failures: usize,
}

impl TickStats {
    /// The `p` quantile (0..1) of the tick times, ms.
    pub fn quantile(&self, p: f64) -> f64 {
        let mut sorted = self.times.clone();
        sorted.sort_by(|x, y| x.total_cmp(y));
        sorted[((sorted.len() - 1) as f64 * p).round() as usize]
    }
}

/// Run `ticks` 60 Hz ticks of `n` agents (after 120 warm-up ticks), timing each.
pub(crate) fn tick_stats(cfg: &TrackerConfig, n: usize, ticks: usize) -> Result<TickStats> {
    let model = BodyModel::standard(cfg)?;
    let mut world = World::new(&model, cfg, n)?;
    let mut root = vec![0.0; 3 * n];
    let mut local = vec![0.0; ROTATION_FLOATS * n];
    let mut pos = vec![0.0; POSITION_FLOATS * n];
    let mut out_local = vec![0.0; ROTATION_FLOATS * n];
    let mut vel = vec![0.0; 3 * n];
    let dt = 1.0 / 60.0;
    let warm = 120;
    let mut st = TickStats { times: Vec::with_capacity(ticks), max_err: 0.0, sum_err: 0.0, failures: 0 };
    for tick in 0..warm + ticks.max(1) {
        synthetic_targets(&model, n, tick as f32 * dt, &mut root, &mut local);
        let targets = Targets::Rotations { root: &root, local: &local };
        let mut out = PoseOut { positions: &mut pos, local: &mut out_local, root_velocity: &mut vel };
        let t0 = Instant::now();
        world.step(&targets, dt, &mut out)?;
        let el = t0.elapsed().as_secs_f64() * 1e3;
        if tick >= warm {
            st.times.push(el);
            for ag in 0..n {
                let s = world.status(ag)?;
                st.max_err = st.max_err.max(s.mean_error_m);
                st.sum_err += s.mean_error_m as f64;
                st.failures += s.failed as usize;
            }
        }
    }
    Ok(st)
}

fn tracker(a: TrackerArgs) -> Result<()> {
    let mut cfg = a.config.tracker_config()?;
    if let Some(i) = a.iterations {
        cfg.solver_iterations = i;
    }
    if let Some(i) = a.pgs_iterations {
        cfg.solver_pgs_iterations = i;
    }
    if let Some(hz) = a.physics_hz {
        cfg.physics_hz = hz;
    }
    let n = a.agents;
    let st = tick_stats(&cfg, n, a.ticks)?;
    let (times, max_err, sum_err, failures) = (&st.times, st.max_err, st.sum_err, st.failures);
    let mut sorted = times.clone();
    sorted.sort_by(|x, y| x.total_cmp(y));
    let median = st.quantile(0.5);
    let p99 = st.quantile(0.99);
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    let mean_err_mm = sum_err / (a.ticks * n) as f64 * 1e3;
    if a.json {
        let j = serde_json::json!({
            "agents": n,
            "tick_hz": 60,
            "physics_hz": cfg.physics_hz,
            "solver_iterations": cfg.solver_iterations,
            "solver_pgs_iterations": cfg.solver_pgs_iterations,
            "ticks": a.ticks,
            "ms_per_tick": {"median": median, "p99": p99, "mean": mean, "max": sorted[sorted.len() - 1]},
            "realtime_factor": (1000.0 / 60.0) / mean,
            "tracking_error_mm": {"mean": mean_err_mm, "max": max_err as f64 * 1e3},
            "failures": failures,
        });
        println!("{j}");
    } else {
        println!(
            "tracker, {n} agents, 60 Hz ticks ({} Hz physics, {} × {} iterations), {} ticks: median {median:.4} ms, p99 {p99:.4} ms, mean {mean:.4} ms; tracking error mean {mean_err_mm:.1} mm, max {:.1} mm, failures {failures}",
            cfg.physics_hz, cfg.solver_iterations, cfg.solver_pgs_iterations, a.ticks, max_err * 1e3
        );
    }
    Ok(())
}
