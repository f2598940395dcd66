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

# The tests' independent MCAP reader (tests/mcap_check: npm's @mcap/core, @foxglove/schemas,
# ajv at the versions package-lock.json pins) in DIR: node from the machine, else Debian's
# nodejs and npm (as root); the packages with `npm ci`. Never fatal: without them the test
# that uses them is skipped, with the reason this writes to DIR/unavailable.
ahead_ensure_mcap_check() {
  local dir=$1 src="$AHEAD_ROOT/tests/mcap_check"
  mkdir -p "$dir"
  rm -f "$dir/unavailable"
  if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
    if [[ "$(id -u)" -eq 0 ]]; then
      echo "== installing: nodejs npm (the tests' independent MCAP reader)" >&2
      { apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends nodejs npm; } >&2 ||
        true
    fi
    if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
      echo "node and npm are not installed (Debian: apt-get install nodejs npm, as root)" >"$dir/unavailable"
      return 0
    fi
  fi
  cp "$src/check_mcap.mjs" "$dir/"
  if [[ -d "$dir/node_modules" ]] && cmp -s "$src/package-lock.json" "$dir/package-lock.json"; then
    return 0
  fi
  cp "$src/package.json" "$src/package-lock.json" "$dir/"
  echo "== npm ci: the tests' independent MCAP reader (tests/mcap_check)" >&2
  if ! (cd "$dir" && npm ci --no-audit --no-fund --ignore-scripts >&2); then
    rm -rf "$dir/node_modules"
    echo "npm ci failed in $dir (no access to the npm registry?)" >"$dir/unavailable"
  fi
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
