#!/usr/bin/env bash
# Build and run every host of the library against the release build:
#   1. the SDK layout (scripts/dist.sh): pkg-config and CMake config files
#   2. samples/c/generate.c: built with pkg-config (shared and static), run; under valgrind
#      (no leaks, no memory errors) and under ASan+UBSan (checked to be really linked)
#   3. C++: physiinter.hpp alone as C++17 (strict), bindings/cpp/tests/test_wrapper.cpp and
#      samples/cpp/game_loop.cpp built with plain c++ and with CMake (find_package and
#      add_subdirectory), run, and run under ASan+UBSan
#   4. Python: `pip install bindings/python` into a scratch venv, the pytest suite against the
#      installed package, samples/python/plot_roots.py -> PNG
#   5. Blender (3.4+, headless): the add-on zip (bindings/blender/package.py) installed and
#      tested by bindings/blender/tests/*.py
# Usage: tests/hosts/run.sh   Env: SKIP_BLENDER=1, SKIP_VALGRIND=1, SKIP_SANITIZERS=1,
#   PHYSIINTER_TEST_BUNDLE (model bundle; default models/tiny-random, exported if missing).
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
source scripts/env.sh
target_dir="${CARGO_TARGET_DIR:-$root/target}"
lib_dir="$target_dir/release"
out="$target_dir/hosts-tests"
data_dir="$(cd "$root/../shared/data/cmu" && pwd)"
py="${PHYSIINTER_PYTHON:-python3}"
CC="${CC:-cc}"
CXX="${CXX:-c++}"
warn=(-Wall -Wextra -Werror -pedantic -Wshadow -Wconversion -Wno-sign-conversion)
step() { echo; echo "--- hosts: $*"; }
rm -rf "$out"
mkdir -p "$out"

[[ -f "$lib_dir/libphysiinter.so" && -f "$lib_dir/libphysiinter.a" ]] || cargo build --release --lib
bundle="${PHYSIINTER_TEST_BUNDLE:-$root/models/tiny-random}"
if [[ ! -f "$bundle/manifest.json" ]]; then
    step "exporting the random-weight test bundle to $bundle"
    "$py" -m training.export --random --out "$bundle"
fi
export PHYSIINTER_ORT_LIB PHYSIINTER_TEST_BUNDLE="$bundle"
[[ -e "$PHYSIINTER_ORT_LIB" ]] || { echo "hosts: ONNX Runtime library missing at $PHYSIINTER_ORT_LIB (scripts/setup.sh)" >&2; exit 1; }

asan_check() {  # the sanitizer runtime must really be in the binary
    if ! nm "$1" 2>/dev/null | grep -q '__asan_init\|__asan_report' && ! ldd "$1" | grep -q libasan; then
        echo "hosts: AddressSanitizer is not linked into $1" >&2; exit 1
    fi
    if ! nm "$1" 2>/dev/null | grep -q '__ubsan_handle' && ! ldd "$1" | grep -q libubsan; then
        echo "hosts: UndefinedBehaviorSanitizer is not linked into $1" >&2; exit 1
    fi
}
asan_run() {  # asan_run LOG CMD...
    local log="$1"; shift
    ASAN_OPTIONS=detect_leaks=1:halt_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
        "$@" >"$log" 2>&1 || { cat "$log"; echo "hosts: ASan/UBSan failed: $*" >&2; exit 1; }
    echo "   asan+ubsan: clean"
}

# ---------------------------------------------------------------- 1. SDK layout
step "SDK layout (scripts/dist.sh)"
sdk="$out/sdk"
SKIP_BUILD=1 scripts/dist.sh "$sdk" >/dev/null
for f in include/physiinter.h include/physiinter.hpp lib/libphysiinter.so lib/libphysiinter.a \
         lib/pkgconfig/physiinter.pc lib/cmake/PhysiInter/PhysiInterConfig.cmake \
         lib/cmake/PhysiInter/PhysiInterConfigVersion.cmake; do
    [[ -f "$sdk/$f" ]] || { echo "hosts: $sdk/$f missing" >&2; exit 1; }
done
export PKG_CONFIG_PATH="$sdk/lib/pkgconfig${PKG_CONFIG_PATH:+:$PKG_CONFIG_PATH}"
[[ "$(pkg-config --modversion physiinter)" == "$(sed -n 's/^version *= *"\(.*\)"/\1/p' Cargo.toml | head -1)" ]]
echo "sdk at $sdk; pkg-config: $(pkg-config --cflags --libs physiinter)"

# ---------------------------------------------------------------- 2. C sample
step "samples/c/generate.c"
pc_cflags=($(pkg-config --cflags physiinter))
pc_libs=($(pkg-config --libs physiinter))
"$CC" -std=c11 "${warn[@]}" -Wstrict-prototypes -O1 -g "${pc_cflags[@]}" samples/c/generate.c \
    -o "$out/generate" "${pc_libs[@]}" -Wl,-rpath,"$sdk/lib"
gen_args=(-m "$bundle" -s 2 --seed 4)
physics_flag=()
if ! "$out/generate" "${gen_args[@]}" -o "$out/probe" "probe" >"$out/probe.log" 2>&1; then
    if grep -q "physical mapping is not available" "$out/probe.log"; then
        echo "   NOTE: this library build has no physical mapping in the generator yet: running with --no-physics"
        physics_flag=(--no-physics)
    else
        cat "$out/probe.log"; exit 1
    fi
fi
"$out/generate" "${gen_args[@]}" "${physics_flag[@]}" -o "$out/c_gen" "two people shake hands" | tee "$out/generate.log" | head -3
for i in 0 1; do
    grep -q '^MOTION' "$out/c_gen_$i.bvh" && grep -q '^Frames: 60' "$out/c_gen_$i.bvh" \
        || { echo "hosts: $out/c_gen_$i.bvh is not a 60-frame BVH" >&2; exit 1; }
done
echo "   wrote c_gen_0.bvh, c_gen_1.bvh (60 frames)"
# static link through pkg-config --static: same request, same seed -> the same motion
"$CC" -std=c11 "${warn[@]}" -O1 "${pc_cflags[@]}" samples/c/generate.c -o "$out/generate_static" \
    $(pkg-config --static --libs physiinter | sed 's/-lphysiinter/-l:libphysiinter.a/')
if ldd "$out/generate_static" | grep -q libphysiinter; then echo "hosts: static build links the .so" >&2; exit 1; fi
"$out/generate" "${gen_args[@]}" "${physics_flag[@]}" -o "$out/c_shared" "two people hug" >/dev/null
"$out/generate_static" "${gen_args[@]}" "${physics_flag[@]}" -o "$out/c_static" "two people hug" >/dev/null
cmp <(sed -n '/^MOTION/,$p' "$out/c_shared_0.bvh") <(sed -n '/^MOTION/,$p' "$out/c_static_0.bvh") \
    || { echo "hosts: static and shared builds generated different motion" >&2; exit 1; }
echo "   static build (libphysiinter.a): same motion as the shared build"
if [[ -z "${SKIP_VALGRIND:-}" ]]; then
    command -v valgrind >/dev/null || { echo "hosts: valgrind not installed" >&2; exit 1; }
    valgrind --quiet --error-exitcode=99 --leak-check=full \
        --show-leak-kinds=definite,indirect,possible --errors-for-leak-kinds=definite,indirect,possible \
        --suppressions="$root/tests/c/valgrind.supp" --suppressions="$root/tests/hosts/valgrind.supp" \
        "$out/generate" -m "$bundle" -s 1 "${physics_flag[@]}" -o "$out/c_vg" "two people wave" \
        >"$out/generate.valgrind.log" 2>&1 || { cat "$out/generate.valgrind.log"; echo "hosts: valgrind failed" >&2; exit 1; }
    echo "   valgrind: no leaks, no errors"
fi
if [[ -z "${SKIP_SANITIZERS:-}" ]]; then
    "$CC" -std=c11 "${warn[@]}" -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined \
        -fno-sanitize-recover=all "${pc_cflags[@]}" samples/c/generate.c -o "$out/generate.asan" \
        "${pc_libs[@]}" -Wl,-rpath,"$sdk/lib"
    asan_check "$out/generate.asan"
    asan_run "$out/generate.asan.log" "$out/generate.asan" -m "$bundle" -s 1 "${physics_flag[@]}" -o "$out/c_asan" "two people wave"
fi

# ---------------------------------------------------------------- 3. C++
step "C++: physiinter.hpp, wrapper test, samples/cpp"
printf '#include "physiinter.hpp"\nint main() { return physiinter_abi_version() == PHYSIINTER_ABI_VERSION ? 0 : 1; }\n' >"$out/hpp_only.cpp"
"$CXX" -std=c++17 "${warn[@]}" -I"$sdk/include" -fsyntax-only "$out/hpp_only.cpp"
echo "   physiinter.hpp compiles alone as C++17 with strict warnings"
cxx_programs=(bindings/cpp/tests/test_wrapper.cpp bindings/cpp/tests/test_tracker.cpp)
[[ -f samples/cpp/game_loop.cpp ]] && cxx_programs+=(samples/cpp/game_loop.cpp)
run_cxx() {  # run_cxx NAME BINARY
    case "$1" in
        test_wrapper) "$2" "$data_dir" "$bundle" ;;
        test_tracker) "$2" "$data_dir" ;;
        game_loop) "$2" "$data_dir/20_02.bvh" "$data_dir/21_02.bvh" ;;
    esac
}
for src in "${cxx_programs[@]}"; do
    name="$(basename "$src" .cpp)"
    echo "-- $name (plain c++)"
    "$CXX" -std=c++17 "${warn[@]}" -O2 -g "${pc_cflags[@]}" "$src" -o "$out/$name" "${pc_libs[@]}" -Wl,-rpath,"$sdk/lib"
    run_cxx "$name" "$out/$name" | tail -4
    if [[ -z "${SKIP_SANITIZERS:-}" ]]; then
        "$CXX" -std=c++17 "${warn[@]}" -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined \
            -fno-sanitize-recover=all "${pc_cflags[@]}" "$src" -o "$out/$name.asan" "${pc_libs[@]}" -Wl,-rpath,"$sdk/lib"
        asan_check "$out/$name.asan"
        ASAN_OPTIONS=detect_leaks=1:halt_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
            run_cxx "$name" "$out/$name.asan" >"$out/$name.asan.log" 2>&1 \
            || { cat "$out/$name.asan.log"; echo "hosts: ASan/UBSan failed: $name" >&2; exit 1; }
        echo "   asan+ubsan: clean"
    fi
done
command -v cmake >/dev/null || { echo "hosts: cmake not installed" >&2; exit 1; }
cmake_dirs=(bindings/cpp/tests)
[[ -f samples/cpp/CMakeLists.txt ]] && cmake_dirs+=(samples/cpp)
for dir in "${cmake_dirs[@]}"; do
    tag="$(echo "$dir" | tr '/' '_')"
    echo "-- $dir with CMake: find_package(PhysiInter) from the SDK"
    cmake -S "$dir" -B "$out/cmake-find-$tag" -DCMAKE_PREFIX_PATH="$sdk" -DCMAKE_BUILD_TYPE=Release \
        >"$out/cmake-find-$tag.log" 2>&1 || { cat "$out/cmake-find-$tag.log"; exit 1; }
    cmake --build "$out/cmake-find-$tag" -j2 >>"$out/cmake-find-$tag.log" 2>&1 \
        || { cat "$out/cmake-find-$tag.log"; exit 1; }
    echo "-- $dir with CMake: add_subdirectory from a parent project"
    mkdir -p "$out/parent-$tag"
    cat >"$out/parent-$tag/CMakeLists.txt" <<CM
cmake_minimum_required(VERSION 3.16)
project(parent_engine CXX)
add_library(PhysiInter::physiinter SHARED IMPORTED)
set_target_properties(PhysiInter::physiinter PROPERTIES
  IMPORTED_LOCATION "$lib_dir/libphysiinter.so" IMPORTED_NO_SONAME TRUE
  INTERFACE_INCLUDE_DIRECTORIES "$root/include;$root/bindings/cpp")
add_subdirectory("$root/$dir" sub)
CM
    cmake -S "$out/parent-$tag" -B "$out/cmake-sub-$tag" -DCMAKE_BUILD_TYPE=Release >"$out/cmake-sub-$tag.log" 2>&1 \
        || { cat "$out/cmake-sub-$tag.log"; exit 1; }
    cmake --build "$out/cmake-sub-$tag" -j2 >>"$out/cmake-sub-$tag.log" 2>&1 || { cat "$out/cmake-sub-$tag.log"; exit 1; }
    for exe in "$out/cmake-find-$tag"/* "$out/cmake-sub-$tag/sub"/*; do
        [[ -f "$exe" && -x "$exe" ]] || continue
        name="$(basename "$exe")"
        case "$name" in test_wrapper_static) kind=test_wrapper ;; *) kind="$name" ;; esac
        if [[ "$name" == *_static ]] && ldd "$exe" | grep -q libphysiinter; then
            echo "hosts: $exe links the shared library" >&2; exit 1
        fi
        echo "   $(basename "$(dirname "$exe")")/$name: $(run_cxx "$kind" "$exe" | tail -1)"
    done
done

# ---------------------------------------------------------------- 4. Python
step "Python: pip install bindings/python, pytest, samples/python"
"$py" -m venv --system-site-packages "$out/venv"
# offline first (the venv sees the system's setuptools/wheel); else pip's isolated build
"$out/venv/bin/python" -m pip install -q --disable-pip-version-check --no-build-isolation --no-deps \
    bindings/python >"$out/pip.log" 2>&1 \
    || "$out/venv/bin/python" -m pip install -q --disable-pip-version-check --no-deps bindings/python \
    >>"$out/pip.log" 2>&1 || { cat "$out/pip.log"; echo "hosts: pip install bindings/python failed" >&2; exit 1; }
# the installed package finds the library through $PHYSIINTER_LIB (it lives outside the repo)
installed="$(cd "$out" && PHYSIINTER_LIB="$lib_dir/libphysiinter.so" "$out/venv/bin/python" -c \
    'import physiinter; print(physiinter.__file__, physiinter.native().path)')"
echo "   installed: $installed"
[[ "$installed" == "$out/venv/"* ]] || { echo "hosts: pip did not install the package into the venv" >&2; exit 1; }
(cd "$out" && PHYSIINTER_LIB="$lib_dir/libphysiinter.so" PHYSIINTER_PYTEST_INSTALLED=1 \
    "$out/venv/bin/python" -m pytest -q -p no:cacheprovider "$root/bindings/python/tests")
PHYSIINTER_LIB="$lib_dir/libphysiinter.so" "$out/venv/bin/python" samples/python/plot_roots.py \
    --model "$bundle" --out "$out/roots.png" --seconds 2 "${physics_flag[@]}" "two people shake hands"
"$py" - "$out/roots.png" <<'PY'
import sys
data = open(sys.argv[1], "rb").read()
assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10000, len(data)
print(f"   {sys.argv[1]}: PNG, {len(data)} bytes")
PY

# ---------------------------------------------------------------- 5. Blender
if [[ -z "${SKIP_BLENDER:-}" ]]; then
    step "Blender add-on (headless)"
    command -v blender >/dev/null || { echo "hosts: blender not installed (.ci/run installs it)" >&2; exit 1; }
    zip="$("$py" bindings/blender/package.py --model "$bundle" --out "$out/blender" | tail -1)"
    echo "   add-on zip: $zip ($(du -h "$zip" | cut -f1))"
    for t in bindings/blender/tests/test_*.py; do
        echo "-- $(basename "$t")"
        rm -rf "$out/blender-user"
        BLENDER_USER_SCRIPTS="$out/blender-user" BLENDER_USER_CONFIG="$out/blender-user/config" \
            PHYSIINTER_BLENDER_ZIP="$zip" \
            blender -b --factory-startup --python-exit-code 1 --python "$t" >"$out/$(basename "$t").log" 2>&1 \
            || { cat "$out/$(basename "$t").log"; echo "hosts: Blender test $t failed" >&2; exit 1; }
        grep -E "bone heads|hand-off|armatures ->|made physical|ALL BLENDER" "$out/$(basename "$t").log" | sed 's/^/   /'
    done
fi
echo
echo "--- hosts: all host tests passed"
