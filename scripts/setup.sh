#!/usr/bin/env bash
# Installs what cog needs on a fresh Debian 12 machine: MuJoCo 2.2.2 and OSMesa from Debian, and
# libtorch 2.11.0 (the pair of tch 0.24) from PyPI into a folder of this checkout.
#
# Idempotent and non-interactive. Run as root, or as a user with sudo.
#
#   scripts/setup.sh            CPU libtorch, slim (~1.3 GB, the default; see README "libtorch")
#   COG_TORCH=full scripts/setup.sh
#                               the whole PyPI torch with its CUDA wheels (~5 GB), for a GPU machine
#
# Afterwards `cargo build --release` finds everything through .cargo/config.toml: no variables to export.
set -euo pipefail
# Debian 12 marks its python3 "externally managed"; we only install into folders of this checkout.
export PIP_BREAK_SYSTEM_PACKAGES=1 PIP_ROOT_USER_ACTION=ignore

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
TORCH_VERSION=2.11.0
MODE=${COG_TORCH:-slim}
DEPS="$ROOT/.deps"
LIBTORCH="$ROOT/.libtorch"

say() { printf 'setup: %s\n' "$*"; }
die() { printf 'setup: error: %s\n' "$*" >&2; exit 1; }

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || die "not root and no sudo: run this script as root"
    SUDO="sudo"
fi

# --- Debian packages --------------------------------------------------------------------------
PKGS=(libmujoco-dev libosmesa6-dev libclang-dev clang pkg-config gcc python3 python3-pip python3-venv fonts-dejavu-core)
missing=()
for p in "${PKGS[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# A python3 that is not Debian's (pyenv, say) with a working pip is as good as python3-pip/-venv.
if python3 -m pip --version >/dev/null 2>&1; then
    filtered=()
    for p in "${missing[@]}"; do
        case "$p" in python3|python3-pip|python3-venv) ;; *) filtered+=("$p") ;; esac
    done
    missing=("${filtered[@]}")
fi
if [ "${#missing[@]}" -gt 0 ]; then
    say "apt-get install ${missing[*]}"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
else
    say "Debian packages already installed (${PKGS[*]})"
fi
[ -f /usr/include/mujoco/mujoco.h ] || die "libmujoco-dev installed but /usr/include/mujoco/mujoco.h is missing"

# --- Rust -------------------------------------------------------------------------------------
if ! command -v cargo >/dev/null; then
    die "cargo not found: install a Rust toolchain >= 1.80 (rustup), then run this script again"
fi

# --- libtorch from PyPI -----------------------------------------------------------------------
stamp="$LIBTORCH/.cog-setup"
want="torch=$TORCH_VERSION mode=$MODE"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    say "libtorch already set up ($want) in $LIBTORCH"
else
    rm -rf "$LIBTORCH"
    case "$MODE" in
    slim)
        # torch's CPU code with the two small CUDA runtime wheels libtorch_cpu.so links against,
        # without the ~4 GB of CUDA kernels: enough for CPU training.
        target="$DEPS/torch-$TORCH_VERSION-slim"
        if [ ! -f "$target/torch/lib/libtorch_cpu.so" ]; then
            say "pip install --no-deps torch==$TORCH_VERSION (+ cuda runtime/cupti stubs) into $target"
            rm -rf "$target"
            python3 -m pip install -q --disable-pip-version-check --no-deps --target "$target" \
                "torch==$TORCH_VERSION" 'nvidia-cuda-runtime==13.0.96.*' 'nvidia-cuda-cupti==13.0.85.*'
        fi
        mkdir -p "$LIBTORCH/lib"
        ln -s "$target/torch/include" "$LIBTORCH/include"
        # Hard links (or copies) in one folder, so that every library finds the others through $ORIGIN.
        for f in "$target/torch/lib/libtorch_cpu.so" "$target/torch/lib/libc10.so" \
                 "$target/torch/lib/libgomp.so.1" "$target/nvidia/cu13/lib/libcudart.so.13" \
                 "$target/nvidia/cu13/lib/libcupti.so.13"; do
            [ -f "$f" ] || die "expected $f in the torch wheels"
            ln -f "$f" "$LIBTORCH/lib/" 2>/dev/null || cp "$f" "$LIBTORCH/lib/"
        done
        # tch links -ltorch; in the CPU-only layout it is an empty stand-in.
        printf '' | gcc -shared -x c - -o "$LIBTORCH/lib/libtorch.so"
        ;;
    full)
        venv="$DEPS/venv"
        if [ ! -x "$venv/bin/python" ]; then
            say "python3 -m venv $venv"
            python3 -m venv "$venv"
        fi
        say "pip install torch==$TORCH_VERSION into $venv (about 5 GB)"
        "$venv/bin/python" -m pip install -q --disable-pip-version-check "torch==$TORCH_VERSION"
        tdir=$("$venv/bin/python" -c 'import os, torch; print(os.path.dirname(torch.__file__))')
        ln -s "$tdir" "$LIBTORCH"
        ;;
    *) die "COG_TORCH must be 'slim' or 'full', not '$MODE'" ;;
    esac
    echo "$want" > "$stamp"
    say "libtorch $TORCH_VERSION ($MODE) ready in $LIBTORCH"
fi
# --- numpy, for the test that reads a dataset from Python ------------------------------------
if [ ! -f "$DEPS/numpy/numpy/__init__.py" ]; then
    say "pip install numpy into $DEPS/numpy (the tests read datasets from Python with it)"
    python3 -m pip install -q --disable-pip-version-check --target "$DEPS/numpy" numpy
else
    say "numpy already in $DEPS/numpy"
fi
say "done: build with 'cargo build --release'"
