// game_loop.cpp -- an engine-style fixed-step loop driving the PhysiInter tracker at 60 Hz.
//
// A two-person CMU clip (two BVH files, loaded through the C ABI at 30 fps) is fed to the
// tracker as rotation targets tick by tick: the clip is sampled at each tick's time (linear
// interpolation of the root, normalized lerp of the quaternions between the two nearest
// frames), played forward and backward (ping-pong) so the run is longer than the clip. The
// "engine" renders at an uneven frame rate and consumes its frame time in fixed 1/60 s ticks
// (the accumulator pattern). At 2 s agent 0's targets are shoved 0.5 m sideways for 6 ticks.
// A second, undisturbed tracker runs the same clip alongside as the reference: agent 0 has
// recovered when its simulated joints are back within 10 cm (mean) of the reference's for 10
// ticks in a row. The sample prints the tracking error and that distance around the shove, the
// per-tick cost of the disturbed tracker (median, p99), and exits non-zero if agent 0 never
// recovers (or the shove did not disturb it).
//
// Build: c++ -std=c++17 game_loop.cpp $(pkg-config --cflags --libs physiinter), or CMake
// (CMakeLists.txt here). Run: game_loop A.bvh B.bvh
#include "physiinter.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace {

constexpr int NJ = PHYSIINTER_NUM_JOINTS;
constexpr float TICK = 1.0f / 60.0f;
constexpr int SHOVE_TICK = 120;       // 2 s in
constexpr int SHOVE_TICKS = 6;        // "a few ticks"
constexpr float SHOVE_M = 0.5f;
constexpr float RECOVERED_M = 0.10f;  // mean joint distance to the undisturbed run
constexpr int RECOVER_HOLD = 10;      // ... for this many consecutive ticks
constexpr int TOTAL_TICKS = 420;      // 7 s

/// Clip targets sampled at any time: person-major copies of the clip's rotations and roots.
struct Targets {
    uint32_t persons = 0, frames = 0;
    float fps = 30.0f;
    std::vector<float> rot;   // [p][f][j][xyzw]
    std::vector<float> pos;   // [p][f][j][xyz]

    /// Frame position of time t with ping-pong playback.
    float frame_at(double t) const {
        const double span = double(frames - 1);
        double f = std::fmod(t * fps, 2.0 * span);
        if (f > span) f = 2.0 * span - f;
        return float(f);
    }

    /// Fill root (3 per person) and local (96 per person) for time t. No allocation.
    void sample(double t, float *root, float *local) const {
        const float f = frame_at(t);
        const uint32_t f0 = std::min(uint32_t(f), frames - 1), f1 = std::min(f0 + 1, frames - 1);
        const float w = f - float(f0);
        for (uint32_t p = 0; p < persons; p++) {
            const float *r0 = &pos[(size_t(p) * frames + f0) * NJ * 3];
            const float *r1 = &pos[(size_t(p) * frames + f1) * NJ * 3];
            for (int k = 0; k < 3; k++) root[3 * p + k] = r0[k] + (r1[k] - r0[k]) * w;
            for (int j = 0; j < NJ; j++) {
                const float *a = &rot[((size_t(p) * frames + f0) * NJ + j) * 4];
                const float *b = &rot[((size_t(p) * frames + f1) * NJ + j) * 4];
                const float dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
                const float s = dot < 0.0f ? -1.0f : 1.0f;
                float q[4], n = 0.0f;
                for (int k = 0; k < 4; k++) {
                    q[k] = a[k] * (1.0f - w) + s * b[k] * w;
                    n += q[k] * q[k];
                }
                n = std::sqrt(n);
                for (int k = 0; k < 4; k++) local[(size_t(p) * NJ + j) * 4 + k] = q[k] / n;
            }
        }
    }
};

double percentile(std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    const size_t i = std::min(v.size() - 1, size_t(q * double(v.size() - 1) + 0.5));
    return v[i];
}

}  // namespace

int main(int argc, char **argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: game_loop A.bvh B.bvh\n");
        return 2;
    }
    try {
        physiinter::check_abi();
        physiinter::Clip clip = physiinter::Clip::load_bvh({argv[1], argv[2]}, 30.0f);
        Targets tg;
        tg.persons = clip.persons();
        tg.frames = clip.frames();
        tg.fps = clip.fps();
        tg.rot = clip.rotations();
        tg.pos = clip.positions();
        if (tg.frames < 2) {
            std::fprintf(stderr, "game_loop: the clip has %u frame(s); need 2 or more\n", tg.frames);
            return 1;
        }
        std::printf("clip: %u persons x %u frames at %.0f fps (%.2f s), ticks at 60 Hz\n", tg.persons,
                    tg.frames, double(tg.fps), double(tg.frames) / double(tg.fps));

        physiinter::BodyModel model = physiinter::BodyModel::create();
        physiinter::Tracker tracker = physiinter::Tracker::create(model, tg.persons);
        physiinter::Tracker reference = physiinter::Tracker::create(model, tg.persons);
        // Engine-side buffers, allocated once.
        std::vector<float> root(size_t(tg.persons) * 3), local(size_t(tg.persons) * NJ * 4);
        physiinter::Poses poses = tracker.make_poses(), ref_poses = reference.make_poses();
        std::vector<double> cost_ms;
        cost_ms.reserve(TOTAL_TICKS);
        std::vector<float> err0(TOTAL_TICKS), dist0(TOTAL_TICKS);

        tg.sample(0.0, root.data(), local.data());
        for (uint32_t p = 0; p < tg.persons; p++)
        {
            tracker.reset(p, &root[size_t(p) * 3], &local[size_t(p) * NJ * 4]);
            reference.reset(p, &root[size_t(p) * 3], &local[size_t(p) * NJ * 4]);
        }

        // Uneven render frames (an engine at ~45-75 fps) consumed in fixed ticks.
        const double frame_times[] = {1.0 / 45, 1.0 / 75, 1.0 / 60, 1.0 / 50, 1.0 / 70};
        double accumulator = 0.0;
        int tick = 0, frame = 0, failures_seen = 0;
        while (tick < TOTAL_TICKS) {
            accumulator += frame_times[frame++ % 5];
            while (accumulator >= double(TICK) && tick < TOTAL_TICKS) {
                accumulator -= double(TICK);
                tg.sample(double(tick) * double(TICK), root.data(), local.data());
                reference.step(root, local, TICK, ref_poses);
                if (tick >= SHOVE_TICK && tick < SHOVE_TICK + SHOVE_TICKS) root[0] += SHOVE_M;
                const auto t0 = std::chrono::steady_clock::now();
                tracker.step(root, local, TICK, poses);
                const auto t1 = std::chrono::steady_clock::now();
                cost_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
                const physiinter_agent_status s = tracker.status(0);
                err0[size_t(tick)] = s.mean_error_m;
                float d = 0.0f;
                for (int j = 0; j < NJ; j++) {
                    const float *a = poses.joint(0, uint32_t(j)), *b = ref_poses.joint(0, uint32_t(j));
                    d += std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                                   (a[2] - b[2]) * (a[2] - b[2])) / float(NJ);
                }
                dist0[size_t(tick)] = d;
                failures_seen = int(s.failures);
                tick++;
            }
        }

        // Tracking before, during and after the shove.
        double before = 0.0;
        for (int i = SHOVE_TICK - 60; i < SHOVE_TICK; i++) before += double(err0[size_t(i)]) / 60.0;
        float peak = 0.0f, peak_dist = 0.0f, before_dist = 0.0f;
        for (int i = SHOVE_TICK; i < SHOVE_TICK + 60; i++) {
            peak = std::max(peak, err0[size_t(i)]);
            peak_dist = std::max(peak_dist, dist0[size_t(i)]);
        }
        for (int i = 0; i < SHOVE_TICK; i++) before_dist = std::max(before_dist, dist0[size_t(i)]);
        int recovered_at = -1, run = 0;
        for (int i = SHOVE_TICK + SHOVE_TICKS; i < TOTAL_TICKS; i++) {
            run = dist0[size_t(i)] < RECOVERED_M ? run + 1 : 0;
            if (run == RECOVER_HOLD) {
                recovered_at = i - RECOVER_HOLD + 1;
                break;
            }
        }
        std::printf("agent 0 mean joint error: %.1f mm before the shove, peak %.1f mm after a %.1f m "
                    "shove for %d ticks; failures recovered: %d (undisturbed run: %u)\n",
                    before * 1e3, double(peak) * 1e3, double(SHOVE_M), SHOVE_TICKS, failures_seen,
                    reference.status(0).failures);
        std::printf("per-tick cost (%u agents, %zu ticks): median %.3f ms, p99 %.3f ms\n", tg.persons,
                    cost_ms.size(), percentile(cost_ms, 0.5), percentile(cost_ms, 0.99));
        std::printf("agent 0 distance to the undisturbed run: %.1f mm max before the shove, peak %.1f mm "
                    "after\n",
                    double(before_dist) * 1e3, double(peak_dist) * 1e3);
        if (before_dist > 0.001f) {
            std::fprintf(stderr, "game_loop: the two trackers differ before the shove (not deterministic?)\n");
            return 1;
        }
        if (peak_dist < 0.2f) {
            std::fprintf(stderr, "game_loop: the shove did not disturb agent 0 (peak %.3f m)\n", double(peak_dist));
            return 1;
        }
        if (recovered_at < 0) {
            std::fprintf(stderr, "game_loop: agent 0 never got back within %.0f mm of the undisturbed run\n",
                         double(RECOVERED_M) * 1e3);
            return 1;
        }
        std::printf("recovered: within %.0f mm of the undisturbed run %d ticks (%.2f s) after the shove ended\n",
                    double(RECOVERED_M) * 1e3, recovered_at - (SHOVE_TICK + SHOVE_TICKS),
                    double(recovered_at - (SHOVE_TICK + SHOVE_TICKS)) / 60.0);
        return 0;
    } catch (const physiinter::Error &e) {
        std::fprintf(stderr, "game_loop: %s (status %u)\n", e.what(), unsigned(e.status()));
        return 1;
    }
}
