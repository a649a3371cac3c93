#!/usr/bin/env bash
# Lay out an installable SDK of the library (no system changes):
#   PREFIX/include/physiinter.h, physiinter.hpp        C header + header-only C++ wrapper
#   PREFIX/lib/libphysiinter.so, libphysiinter.a       shared and static library (release)
#   PREFIX/lib/pkgconfig/physiinter.pc                 pkg-config (relocatable: ${pcfiledir})
#   PREFIX/lib/cmake/PhysiInter/PhysiInterConfig.cmake (+ ConfigVersion): find_package(PhysiInter)
#       targets PhysiInter::physiinter (shared) and PhysiInter::physiinter_static
#   PREFIX/share/physiinter/                           README, samples
# Usage: scripts/dist.sh [PREFIX]   (default: out/dist/physiinter-VERSION; builds --release if needed)
# Env:   SKIP_BUILD=1 uses the existing target/release build as is.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
version="$(sed -n 's/^version *= *"\(.*\)"/\1/p' Cargo.toml | head -1)"
prefix="${1:-$root/out/dist/physiinter-$version}"
target_dir="${CARGO_TARGET_DIR:-$root/target}"
lib_dir="$target_dir/release"
if [[ -z "${SKIP_BUILD:-}" ]]; then
    cargo build --release --lib --quiet
fi
for f in "$lib_dir/libphysiinter.so" "$lib_dir/libphysiinter.a"; do
    [[ -f "$f" ]] || { echo "dist: $f missing (cargo build --release)" >&2; exit 1; }
done
rm -rf "$prefix"
mkdir -p "$prefix/include" "$prefix/lib/pkgconfig" "$prefix/lib/cmake/PhysiInter" "$prefix/share/physiinter"
install -m 644 include/physiinter.h bindings/cpp/physiinter.hpp "$prefix/include/"
install -m 755 "$lib_dir/libphysiinter.so" "$prefix/lib/"
install -m 644 "$lib_dir/libphysiinter.a" "$prefix/lib/"
# Libraries the Rust staticlib needs from the system (as rustc --print native-static-libs says).
static_libs="-lgcc_s -lutil -lrt -lpthread -lm -ldl -lc"

cat >"$prefix/lib/pkgconfig/physiinter.pc" <<PC
prefix=\${pcfiledir}/../..
libdir=\${prefix}/lib
includedir=\${prefix}/include

Name: physiinter
Description: Text-driven two-person motion generation and physical mapping (C ABI)
Version: $version
Cflags: -I\${includedir}
Libs: -L\${libdir} -lphysiinter
Libs.private: $static_libs
PC

cat >"$prefix/lib/cmake/PhysiInter/PhysiInterConfig.cmake" <<'CM'
# PhysiInter CMake package: find_package(PhysiInter CONFIG) gives
#   PhysiInter::physiinter         the shared library (libphysiinter.so) + include dir
#   PhysiInter::physiinter_static  the static library (libphysiinter.a) + its system libraries
get_filename_component(_physiinter_prefix "${CMAKE_CURRENT_LIST_DIR}/../../.." ABSOLUTE)
include(CMakeFindDependencyMacro)
set(THREADS_PREFER_PTHREAD_FLAG ON)
find_dependency(Threads)
if(NOT TARGET PhysiInter::physiinter)
  add_library(PhysiInter::physiinter SHARED IMPORTED)
  set_target_properties(PhysiInter::physiinter PROPERTIES
    IMPORTED_LOCATION "${_physiinter_prefix}/lib/libphysiinter.so"
    IMPORTED_NO_SONAME TRUE
    INTERFACE_INCLUDE_DIRECTORIES "${_physiinter_prefix}/include")
endif()
if(NOT TARGET PhysiInter::physiinter_static)
  add_library(PhysiInter::physiinter_static STATIC IMPORTED)
  set_target_properties(PhysiInter::physiinter_static PROPERTIES
    IMPORTED_LOCATION "${_physiinter_prefix}/lib/libphysiinter.a"
    INTERFACE_INCLUDE_DIRECTORIES "${_physiinter_prefix}/include"
    INTERFACE_LINK_LIBRARIES "Threads::Threads;m;dl;rt;util")
endif()
set(PhysiInter_INCLUDE_DIR "${_physiinter_prefix}/include")
set(PhysiInter_FOUND TRUE)
unset(_physiinter_prefix)
CM

cat >"$prefix/lib/cmake/PhysiInter/PhysiInterConfigVersion.cmake" <<CM
# Compatible when the major version matches and the installed version is not older.
set(PACKAGE_VERSION "$version")
if(PACKAGE_FIND_VERSION_MAJOR STREQUAL "${version%%.*}" AND NOT PACKAGE_VERSION VERSION_LESS PACKAGE_FIND_VERSION)
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
  if(PACKAGE_FIND_VERSION STREQUAL PACKAGE_VERSION)
    set(PACKAGE_VERSION_EXACT TRUE)
  endif()
else()
  set(PACKAGE_VERSION_COMPATIBLE FALSE)
endif()
CM

install -m 644 README.md "$prefix/share/physiinter/"
mkdir -p "$prefix/share/physiinter/samples"
for s in samples/c samples/cpp; do [[ -d "$s" ]] && cp -r "$s" "$prefix/share/physiinter/samples/"; done
echo "$prefix"
