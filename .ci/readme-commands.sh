#!/usr/bin/env bash
# Runs the README's Quick start exactly as written: every command in the ```sh
# blocks under "## Quick start", in order, in one shell, in a fresh clone of this repository's
# HEAD (so nothing untracked in this checkout can help them), stopping at the first
# failure. The README cannot drift from the code without CI going red.
#
#   bash .ci/readme-commands.sh            # run them
#   bash .ci/readme-commands.sh --list     # only print them
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
commands=$(awk '
    /^## / { inside = ($0 == "## Quick start") }
    inside && /^```sh$/ { fence = 1; next }
    inside && /^```$/ { fence = 0; next }
    inside && fence && !/^[[:space:]]*(#|$)/ { print }
' "$repo/README.md")
if [ -z "$commands" ]; then
    echo "readme-commands.sh: no \`\`\`sh commands under '## Quick start' in README.md" >&2
    exit 1
fi
if [ "${1:-}" = "--list" ]; then
    echo "$commands"
    exit 0
fi
clone=$(mktemp -d)
trap 'rm -rf "$clone"' EXIT
git clone -q "$repo" "$clone"
# Registry dependencies are shared with this checkout's build; the workspace's own
# crates are rebuilt at the clone's path.
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$repo/target}"
cd "$clone"
# One shell, as a user's terminal: a `cd` or `export` carries to the next command.
bash -euo pipefail -c "PS4='\$ '; set -x
$commands"
