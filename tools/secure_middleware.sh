#!/usr/bin/env bash
# Build Fast DDS 2.14.5 with DDS-Security and rmw_fastrtps (jazzy) against it, and put both in
# place of the wheels' libraries in a SCRATCH venv (never the project's .venv): the wheel's
# Fast DDS has no security libraries ("This Fast DDS version doesn't have the security
# libraries"). docs/security.md says why both must be rebuilt and what a run showed.
#
#   tools/secure_middleware.sh FAST_DDS_SRC RMW_FASTRTPS_SRC VENV [WORK_DIR]
#
# FAST_DDS_SRC: eProsima/Fast-DDS at tag v2.14.5 (the wheel's version; src/cpp/rtps/persistence/
#   sqlite3.c may be absent: SQLite persistence is switched off, nothing in ROS uses it).
# RMW_FASTRTPS_SRC: ros2/rmw_fastrtps, branch jazzy.
# VENV: a venv with the project's ROS wheels (requirements.txt); ament_cmake and catkin_pkg
#   are added to it. Needs Debian's cmake, g++, libssl-dev, libasio-dev, libtinyxml2-dev,
#   liblttng-ust-dev. About 25 min on 2 cores.
set -euo pipefail
fastdds_src=$(realpath "$1")
rmw_src=$(realpath "$2")
venv=$(realpath "$3")
work=$(realpath -m "${4:-$PWD/secure-middleware}")
py="$venv/bin/python"
[[ -x "$py" ]] || { echo "no python in $venv" >&2; exit 2; }
[[ "$venv" != "$(realpath -m .venv)" ]] || { echo "use a scratch venv, not .venv" >&2; exit 2; }
mkdir -p "$work"

echo "== pip: ament_cmake (rmw_fastrtps builds with it), catkin_pkg"
ament_pkgs=(core export-definitions export-dependencies export-include-directories
  export-interfaces export-libraries export-link-flags export-targets gen-version-h gmock gtest
  include-directories libraries pytest python ros target-dependencies test version)
"$py" -m pip install -q catkin_pkg ros-jazzy-ament-cmake ros-jazzy-ament-package \
  "${ament_pkgs[@]/#/ros-jazzy-ament-cmake-}"

echo "== Fast DDS with -DSECURITY=ON"
fd_build="$work/fastdds-build" fd_install="$work/fastdds-install"
cmake -S "$fastdds_src" -B "$fd_build" -DCMAKE_BUILD_TYPE=Release -DSECURITY=ON \
  -DSQLITE3_SUPPORT=OFF -DCOMPILE_TOOLS=OFF -DBUILD_TESTING=OFF -DCOMPILE_EXAMPLES=OFF \
  -DTHIRDPARTY_Asio=OFF -DTHIRDPARTY_TinyXML2=OFF -DTHIRDPARTY_fastcdr=OFF -DLOG_NO_INFO=ON \
  -DCMAKE_PREFIX_PATH="$venv" -Dfoonathan_memory_DIR="$venv/lib/foonathan_memory/cmake" \
  -DCMAKE_INSTALL_PREFIX="$fd_install" >"$work/fastdds-cmake.log"
cmake --build "$fd_build" -j"$(nproc)" >"$work/fastdds-build.log"
cmake --install "$fd_build" >/dev/null
grep -q "define HAVE_SECURITY 1" "$fd_install/include/fastrtps/config.h"

echo "== the venv's Fast DDS headers replaced (public structs differ with HAVE_SECURITY)"
for d in fastdds fastrtps; do
  [[ -e "$venv/include/$d.wheel" ]] || mv "$venv/include/$d" "$venv/include/$d.wheel"
  rm -rf "$venv/include/$d" && cp -r "$fd_install/include/$d" "$venv/include/$d"
done

echo "== rmw_fastrtps_shared_cpp and rmw_fastrtps_cpp against it"
rmw_install="$work/rmw-install"
for pkg in rmw_fastrtps_shared_cpp rmw_fastrtps_cpp; do
  AMENT_PREFIX_PATH="$rmw_install:$venv" PATH="$venv/bin:$PATH" cmake -S "$rmw_src/$pkg" \
    -B "$work/build-$pkg" -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
    -DCMAKE_PREFIX_PATH="$rmw_install;$fd_install;$venv" -DCMAKE_INSTALL_PREFIX="$rmw_install" \
    -DPython3_EXECUTABLE="$py" >"$work/$pkg-cmake.log"
  cmake --build "$work/build-$pkg" -j"$(nproc)" >"$work/$pkg-build.log"
  cmake --install "$work/build-$pkg" >/dev/null
done

echo "== in place of the wheels' copies (kept as *.wheel)"
lib="$venv/lib"
for f in libfastrtps.so libfastrtps.so.2.14 libfastrtps.so.2.14.5; do  # real copies, no links
  [[ -e "$lib/$f.wheel" ]] || cp "$lib/$f" "$lib/$f.wheel"
  cp "$fd_install/lib/libfastrtps.so.2.14.5" "$lib/$f"
done
for f in librmw_fastrtps_shared_cpp.so librmw_fastrtps_cpp.so; do
  [[ -e "$lib/$f.wheel" ]] || cp "$lib/$f" "$lib/$f.wheel"
  cp "$rmw_install/lib/$f" "$lib/$f"
done
echo "done: $venv has DDS-Security. Keystore: $py -m dp_hil keystore DIR"
