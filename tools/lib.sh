# Shared by tools/demo and tools/test: install missing Debian packages, configure and
# build. Sourced, not run.
AHEAD_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
AHEAD_JOBS=${AHEAD_JOBS:-$(nproc)}

ahead_missing_packages() {
  local pkg missing=()
  while read -r pkg; do
    [[ -z "$pkg" || "$pkg" == \#* ]] && continue
    if [[ "$(dpkg-query -W -f='${db:Status-Status}' "$pkg" 2>/dev/null)" != "installed" ]]; then
      missing+=("$pkg")
    fi
  done < "$AHEAD_ROOT/tools/packages.txt"
  echo "${missing[@]}"
}

# Installs what tools/packages.txt lists and the machine lacks; as non-root prints the
# exact command and exits 2.
ahead_ensure_packages() {
  local missing
  missing=$(ahead_missing_packages)
  [[ -z "$missing" ]] && return 0
  local cmd="apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends $missing"
  if [[ "$(id -u)" -ne 0 ]]; then
    echo "AHead needs Debian packages that are missing. Run as root:" >&2
    echo "  $cmd" >&2
    exit 2
  fi
  echo "== installing: $missing" >&2
  apt-get update -q >&2
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $missing >&2
}

# ahead_build DIR TARGET [cmake args...]: configure (cheap when nothing changed), then
# build TARGET ("all" for everything) incrementally.
ahead_build() {
  local dir=$1 target=$2; shift 2
  local werror=OFF
  [[ "${CI:-}" == "true" ]] && werror=ON
  cmake -S "$AHEAD_ROOT" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DAHEAD_WERROR=$werror "$@" >&2
  cmake --build "$dir" --target "$target" -j "$AHEAD_JOBS" >&2
}
