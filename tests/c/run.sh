#!/usr/bin/env bash
# Compile and run every tests/c/*.c against include/physiinter.h and the cdylib, with strict
# warnings, three ways: plain, under valgrind (leaks and memory errors fail the run), and
# built with AddressSanitizer + UndefinedBehaviorSanitizer (checked to be really linked).
# Also checks that the header compiles alone as C11 and C++17.
#
# Usage: tests/c/run.sh            (uses the release build; builds it if missing)
# Env:   PHYSIINTER_PROFILE=debug|release (default release), CC, CXX,
#        PHYSIINTER_C_TESTS="test_abi test_x" (subset), SKIP_VALGRIND=1, SKIP_SANITIZERS=1.
# Each test program gets the CMU data directory as argv[1] and runs in the repository root.
set -euo pipefail

root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
profile="${PHYSIINTER_PROFILE:-release}"
target_dir="${CARGO_TARGET_DIR:-$root/target}"
lib_dir="$target_dir/$profile"
data_dir="$(cd "$root/../shared/data/cmu" && pwd)"
CC="${CC:-cc}"
CXX="${CXX:-c++}"
warn=(-Wall -Wextra -Werror -pedantic -Wshadow -Wstrict-prototypes -Wconversion -Wno-sign-conversion)
out="$target_dir/c-tests"
mkdir -p "$out"

if [[ ! -f "$lib_dir/libphysiinter.so" ]]; then
    if [[ "$profile" == release ]]; then cargo build --release --lib; else cargo build --lib; fi
fi
echo "== C tests against $lib_dir/libphysiinter.so"

# 1. The header alone, as C11 and as C++17; then its *_default macros used (and the exported
#    functions of the same names reached by name in parentheses), as C11 and C++17.
printf '#include "physiinter.h"\nint main(void) { return physiinter_abi_version() == PHYSIINTER_ABI_VERSION ? 0 : 1; }\n' >"$out/header_only.c"
"$CC" -std=c11 "${warn[@]}" -Iinclude -fsyntax-only "$out/header_only.c"
"$CXX" -std=c++17 -Wall -Wextra -Werror -pedantic -Iinclude -fsyntax-only -x c++ "$out/header_only.c"
cat >"$out/header_macros.c" <<'EOF_MACROS'
#include "physiinter.h"
int main(void) {
    physiinter_bvh_options o;
    physiinter_generator_config g;
    physiinter_request r;
    physiinter_tracker_config t;
    physiinter_status (*old_fn)(physiinter_request *) = physiinter_request_default;
    unsigned bad = 0;
    bad |= physiinter_bvh_options_default(&o) | physiinter_generator_config_default(&g);
    bad |= physiinter_request_default(&r) | physiinter_tracker_config_default(&t);
    bad |= (physiinter_request_default)(&r) | old_fn(&r);
    return bad == 0 && o.struct_size == sizeof o && t.struct_size == sizeof t ? 0 : 1;
}
EOF_MACROS
"$CC" -std=c11 "${warn[@]}" -Iinclude -fsyntax-only "$out/header_macros.c"
"$CXX" -std=c++17 -Wall -Wextra -Werror -pedantic -Wshadow -Wconversion -Iinclude -fsyntax-only -x c++ "$out/header_macros.c"
echo "header: compiles alone, and with its *_default macros used, as C11 and C++17 with strict warnings"

if [[ -n "${PHYSIINTER_C_TESTS:-}" ]]; then
    tests=()
    for t in $PHYSIINTER_C_TESTS; do tests+=("tests/c/$t.c"); done
else
    tests=(tests/c/*.c)
fi

have_valgrind=0
if [[ -z "${SKIP_VALGRIND:-}" ]]; then
    if command -v valgrind >/dev/null; then have_valgrind=1; else
        echo "valgrind not installed (scripts/setup.sh / .ci/run install it)" >&2; exit 1
    fi
fi

link=(-L"$lib_dir" -Wl,-rpath,"$lib_dir" -lphysiinter -lm -pthread)
for src in "${tests[@]}"; do
    name="$(basename "$src" .c)"
    echo "-- $name"
    # plain
    "$CC" -std=c11 "${warn[@]}" -O1 -g -Iinclude "$src" -o "$out/$name" "${link[@]}"
    "$out/$name" "$data_dir"
    # valgrind: memory errors and definite/indirect/possible leaks fail the run
    if [[ "$have_valgrind" == 1 ]]; then
        valgrind --quiet --error-exitcode=99 --leak-check=full \
            --show-leak-kinds=definite,indirect,possible \
            --errors-for-leak-kinds=definite,indirect,possible \
            --suppressions="$root/tests/c/valgrind.supp" \
            "$out/$name" "$data_dir" >"$out/$name.valgrind.log" 2>&1 || {
            cat "$out/$name.valgrind.log"; echo "valgrind failed for $name" >&2; exit 1; }
        echo "   valgrind: clean"
    fi
    # ASan + UBSan (LeakSanitizer included): the Rust side allocates through the same malloc,
    # so leaks of handles are found too.
    if [[ -z "${SKIP_SANITIZERS:-}" ]]; then
        "$CC" -std=c11 "${warn[@]}" -O1 -g -fno-omit-frame-pointer \
            -fsanitize=address,undefined -fno-sanitize-recover=all -Iinclude "$src" \
            -o "$out/$name.asan" "${link[@]}"
        # Check that the sanitizer runtime is really linked (not silently dropped).
        # (via files, not pipes: `grep -q` closing a pipe early fails the pipeline under pipefail)
        nm "$out/$name.asan" >"$out/$name.asan.nm" 2>/dev/null || true
        ldd "$out/$name.asan" >"$out/$name.asan.ldd" 2>/dev/null || true
        if ! grep -q '__asan_init\|__asan_report' "$out/$name.asan.nm" \
            && ! grep -q libasan "$out/$name.asan.ldd"; then
            echo "AddressSanitizer is not linked into $name.asan" >&2; exit 1
        fi
        ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:halt_on_error=1 \
            UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
            "$out/$name.asan" "$data_dir" >"$out/$name.asan.log" 2>&1 || {
            cat "$out/$name.asan.log"; echo "ASan/UBSan failed for $name" >&2; exit 1; }
        echo "   asan+ubsan: clean"
    fi
done
echo "== C tests: ${#tests[@]} program(s) passed"
