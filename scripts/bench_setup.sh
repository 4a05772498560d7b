# Sourced by the bench scripts: the peer's pinned venv (shared/bench/README.md),
# made once in $WORK/venv, and the binary to time ($MAGSWARM, or a release
# build of this repository). Needs ROOT and WORK; sets PY and MAGSWARM.
PY="$WORK/venv/bin/python"
if [ "${WITH_PEER:-1}" = 1 ] && ! "$PY" -c 'import numpy, pandas, scipy, ppigrf' 2>/dev/null; then
  python3 -m venv "$WORK/venv"
  "$WORK/venv/bin/pip" install -q numpy==2.4.6 pandas==3.1.2 scipy==1.17.1 ppigrf==2.1.0
fi
if [ -z "${MAGSWARM:-}" ]; then
  cargo build --release -q -p magswarm --manifest-path "$ROOT/Cargo.toml"
  MAGSWARM=${CARGO_TARGET_DIR:-$ROOT/target}/release/magswarm
fi
