#!/usr/bin/env bash
# Installs MuJoCo 3.17.0 for the `mujoco` feature and builds, lints and tests freefloat with it.
#
# The library comes from the PyPI wheel `mujoco==3.17.0` (the only source reachable here besides
# the package registries; `mujoco-rs`'s own download feature needs the network), installed with
# pip into `.mujoco/py` of this checkout (ignored by git). `.mujoco/lib` holds `libmujoco.so` and
# `libmujoco.so.3.17.0`, links to the wheel's library: the crate's build script links against
# `MUJOCO_DYNAMIC_LINK_DIR`, and freefloat's build script writes that folder as an rpath into the
# binaries it links, so `./target/release/freefloat --engine mujoco` runs without
# `LD_LIBRARY_PATH`. Idempotent: a second run finds the library and skips the install.
#
#   scripts/mujoco.sh            install (once), then build and run the MuJoCo tests
#   scripts/mujoco.sh --ci       also clippy and `freefloat check` with the feature (`.ci/run`)
#   source scripts/mujoco.sh --env   only export the variables, for cargo commands of your own
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
version=3.17.0
py="$root/.mujoco/py"
lib="$root/.mujoco/lib"
so="$py/mujoco/libmujoco.so.$version"

if [ ! -f "$so" ]; then
  echo "mujoco.sh: installing the PyPI wheel mujoco==$version into $py" >&2
  python3 -m pip install --quiet --disable-pip-version-check --no-deps \
    --target "$py" "mujoco==$version"
fi
if [ ! -f "$so" ]; then
  echo "mujoco.sh: the wheel did not ship $so" >&2
  exit 1
fi
mkdir -p "$lib"
ln -sfn "$so" "$lib/libmujoco.so.$version"
ln -sfn "$so" "$lib/libmujoco.so"
export MUJOCO_DYNAMIC_LINK_DIR="$lib"
export LD_LIBRARY_PATH="$lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"

if [ "${1:-}" = "--env" ]; then
  # Sourced for its variables only.
  return 0 2>/dev/null || exit 0
fi

cd "$root"
cargo test --release --features mujoco --no-run
cargo test --release --features mujoco --test tests -- mujoco::
if [ "${1:-}" = "--ci" ]; then
  cargo clippy --all-targets --features mujoco -- -D warnings
  # Every shipped scenario against its baseline with every engine, the MuJoCo rows included
  # (the binary the feature build above linked); exit 0 only when every figure holds.
  ./target/release/freefloat check
fi
