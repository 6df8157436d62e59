#!/bin/sh
# Installs coilc's C library into PREFIX:
#
#   PREFIX/include/coilc.h
#   PREFIX/lib/libcoilc.so.VERSION        the shared library (soname libcoilc.so.ABI)
#   PREFIX/lib/libcoilc.so.ABI -> libcoilc.so.VERSION
#   PREFIX/lib/libcoilc.so     -> libcoilc.so.ABI
#   PREFIX/lib/libcoilc.a                 the static library (needs -lpthread -ldl -lm)
#   PREFIX/lib/pkgconfig/coilc.pc         pkg-config --cflags --libs coilc [--static]
#   PREFIX/lib/cmake/coilc/coilcConfig.cmake, coilcConfigVersion.cmake
#                                         find_package(coilc) -> coilc::coilc (shared),
#                                         coilc::coilc_static
#
# VERSION is the workspace version (Cargo.toml), ABI is COILC_ABI_VERSION
# (crates/coilc-capi/src/lib.rs, also in coilc.h). The CMake files locate
# the prefix relative to themselves (the tree can be moved); coilc.pc names
# PREFIX as given.
#
#   scripts/install-capi.sh PREFIX            builds with `cargo build -p coilc-capi --release`
#   scripts/install-capi.sh PREFIX LIBDIR     installs the libcoilc_capi.{so,a} already in LIBDIR
#                                             (the test uses the ones `cargo test` built)
set -eu
if [ $# -lt 1 ] || [ $# -gt 2 ]; then
  echo "usage: $0 PREFIX [LIBDIR]" >&2
  exit 2
fi
ROOT=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$1"
PREFIX=$(cd "$1" && pwd)
if [ $# -eq 2 ]; then
  LIBDIR=$2
else
  (cd "$ROOT" && cargo build -p coilc-capi --release --quiet)
  LIBDIR=${CARGO_TARGET_DIR:-$ROOT/target}/release
fi
for f in libcoilc_capi.so libcoilc_capi.a; do
  if [ ! -f "$LIBDIR/$f" ]; then
    echo "$0: $LIBDIR/$f not found" >&2
    exit 1
  fi
done

VERSION=$(sed -n 's/^version = "\([0-9][0-9.]*\)"$/\1/p' "$ROOT/Cargo.toml" | head -n 1)
ABI=$(sed -n 's/^pub const COILC_ABI_VERSION: c_int = \([0-9][0-9]*\);$/\1/p' \
  "$ROOT/crates/coilc-capi/src/lib.rs")
HEADER_ABI=$(sed -n 's/^#define COILC_ABI_VERSION \([0-9][0-9]*\)$/\1/p' \
  "$ROOT/crates/coilc-capi/include/coilc.h")
if [ -z "$VERSION" ] || [ -z "$ABI" ] || [ "$ABI" != "$HEADER_ABI" ]; then
  echo "$0: version '$VERSION', ABI '$ABI' (lib.rs) / '$HEADER_ABI' (coilc.h) not found or different" >&2
  exit 1
fi
PTR=$(($(getconf LONG_BIT) / 8))
MAJOR=${VERSION%%.*}
REST=${VERSION#*.}
MINOR=${REST%%.*}

mkdir -p "$PREFIX/include" "$PREFIX/lib/pkgconfig" "$PREFIX/lib/cmake/coilc"
install -m 644 "$ROOT/crates/coilc-capi/include/coilc.h" "$PREFIX/include/coilc.h"
install -m 755 "$LIBDIR/libcoilc_capi.so" "$PREFIX/lib/libcoilc.so.$VERSION"
ln -sf "libcoilc.so.$VERSION" "$PREFIX/lib/libcoilc.so.$ABI"
ln -sf "libcoilc.so.$ABI" "$PREFIX/lib/libcoilc.so"
install -m 644 "$LIBDIR/libcoilc_capi.a" "$PREFIX/lib/libcoilc.a"

cat >"$PREFIX/lib/pkgconfig/coilc.pc" <<EOF
prefix=$PREFIX
exec_prefix=\${prefix}
libdir=\${exec_prefix}/lib
includedir=\${prefix}/include

Name: coilc
Description: Iterative learning control for constrained robot arms (robot side, C ABI $ABI)
Version: $VERSION
Libs: -L\${libdir} -lcoilc
Libs.private: -lpthread -ldl -lm
Cflags: -I\${includedir}
EOF

cat >"$PREFIX/lib/cmake/coilc/coilcConfig.cmake" <<EOF
# coilc $VERSION (C ABI $ABI), installed by scripts/install-capi.sh.
#   find_package(coilc $MAJOR.$MINOR REQUIRED)
#   target_link_libraries(app PRIVATE coilc::coilc)         # shared, libcoilc.so.$ABI
#   target_link_libraries(app PRIVATE coilc::coilc_static)  # static
get_filename_component(_coilc_prefix "\${CMAKE_CURRENT_LIST_DIR}/../../.." ABSOLUTE)
if(NOT TARGET coilc::coilc)
  add_library(coilc::coilc SHARED IMPORTED)
  set_target_properties(coilc::coilc PROPERTIES
    IMPORTED_LOCATION "\${_coilc_prefix}/lib/libcoilc.so.$VERSION"
    IMPORTED_SONAME "libcoilc.so.$ABI"
    INTERFACE_INCLUDE_DIRECTORIES "\${_coilc_prefix}/include")
endif()
if(NOT TARGET coilc::coilc_static)
  add_library(coilc::coilc_static STATIC IMPORTED)
  set_target_properties(coilc::coilc_static PROPERTIES
    IMPORTED_LOCATION "\${_coilc_prefix}/lib/libcoilc.a"
    INTERFACE_INCLUDE_DIRECTORIES "\${_coilc_prefix}/include"
    INTERFACE_LINK_LIBRARIES "pthread;dl;m")
endif()
set(coilc_ABI_VERSION $ABI)
unset(_coilc_prefix)
EOF

# Before 1.0 a minor release may break the API: compatible means the same
# major.minor and a patch at least the one asked for (as Cargo reads 0.x).
cat >"$PREFIX/lib/cmake/coilc/coilcConfigVersion.cmake" <<EOF
set(PACKAGE_VERSION "$VERSION")
if(PACKAGE_FIND_VERSION VERSION_GREATER PACKAGE_VERSION)
  set(PACKAGE_VERSION_COMPATIBLE FALSE)
elseif(NOT PACKAGE_FIND_VERSION_MAJOR STREQUAL "$MAJOR")
  set(PACKAGE_VERSION_COMPATIBLE FALSE)
elseif("$MAJOR" STREQUAL "0" AND NOT PACKAGE_FIND_VERSION_MINOR STREQUAL "$MINOR")
  set(PACKAGE_VERSION_COMPATIBLE FALSE)
else()
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
  if(PACKAGE_FIND_VERSION STREQUAL PACKAGE_VERSION)
    set(PACKAGE_VERSION_EXACT TRUE)
  endif()
endif()
# Built for $PTR-byte pointers: unsuitable for a build with others.
if(CMAKE_SIZEOF_VOID_P AND NOT CMAKE_SIZEOF_VOID_P EQUAL $PTR)
  set(PACKAGE_VERSION_UNSUITABLE TRUE)
endif()
EOF
echo "installed coilc $VERSION (C ABI $ABI, soname libcoilc.so.$ABI) into $PREFIX"
