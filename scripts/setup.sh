# Shared set-up for the project's commands: sourced, not run. Installs what is missing and skips
# what is already there, so it is cheap on a machine that has everything.
#   ensure_debian_packages PKG...   Debian packages (apt-get), as root or through sudo
#   ensure_python_venv              .venv/ with the pinned requirements of tests/requirements.txt
#   ensure_rust_components          rustfmt and clippy for the toolchain in use
#   warn_if_low_disk GIB            a warning when the checkout's disk has less than GIB GiB free
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export ROOT
cd "$ROOT"

# Debian packages the build needs: pkg-config and libclang (bindgen, for the `fmi` crate that
# the harness imports FMUs with); fontconfig, freetype and a font (plotters, for the plots).
PROJECT_DEBIAN_PACKAGES="pkg-config libclang-dev libfontconfig-dev libfreetype-dev fonts-dejavu-core"
export PROJECT_DEBIAN_PACKAGES

log() { printf '\033[1m==> %s\033[0m\n' "$*" >&2; }

ensure_debian_packages() {
    local missing=()
    for p in "$@"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
    done
    [ ${#missing[@]} -eq 0 ] && return 0
    log "installing Debian packages: ${missing[*]}"
    local sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    # `env` inside sudo: sudo's env_reset would drop DEBIAN_FRONTEND.
    $sudo env DEBIAN_FRONTEND=noninteractive apt-get update -qq
    $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        -o DPkg::Lock::Timeout=120 "${missing[@]}"
}

# A fresh clone's test command writes 4.5 GB (target/ 3.5 GB, fuzz/target 0.6 GB, .venv 0.3 GB,
# measured 2026-12-25); a full disk shows up late, as rustc's "No space left on device".
warn_if_low_disk() {
    local free_kib
    free_kib=$(df -Pk "$ROOT" | awk 'NR == 2 {print $4}')
    if [ "$free_kib" -lt $(($1 * 1024 * 1024)) ]; then
        log "warning: $((free_kib / 1024 / 1024)) GiB free on the disk of $ROOT; this command needs about $1 GiB (target/, fuzz/target/, .venv/) and may fail with 'No space left on device'"
    fi
}

ensure_rust_components() {
    command -v cargo >/dev/null || { echo "cargo not found: install the Rust toolchain (rustup)" >&2; exit 1; }
    for c in rustfmt clippy; do
        if ! cargo "${c/rustfmt/fmt}" --version >/dev/null 2>&1; then
            log "adding rust component $c"
            rustup component add "$c"
        fi
    done
}

# The project-local virtual environment. Re-installs only when the requirements file changes.
ensure_python_venv() {
    local req="$ROOT/tests/requirements.txt" venv="$ROOT/.venv"
    [ -f "$req" ] || return 0
    local stamp="$venv/.requirements.sha256"
    # A venv whose interpreter is gone (e.g. after a Python upgrade) is made anew.
    if ! "$venv/bin/python" -c "" 2>/dev/null; then
        log "creating $venv"
        rm -f "$stamp"
        if ! python3 -m venv --clear "$venv" 2>/dev/null; then
            # Debian's python3 without ensurepip: the venv module is a separate package.
            rm -rf "$venv"
            ensure_debian_packages python3-venv
            python3 -m venv "$venv"
        fi
    fi
    local want
    want="$(sha256sum "$req" | cut -d' ' -f1)"
    if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
        log "installing Python packages from tests/requirements.txt into .venv"
        "$venv/bin/python" -m pip install -q --disable-pip-version-check -r "$req"
        echo "$want" >"$stamp"
    fi
    export PATH="$venv/bin:$PATH"
}
