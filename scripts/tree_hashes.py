"""sha256 of every file under a folder, as sorted JSON (a recorded byte-identity check).

Used to show that a refactor leaves converter outputs byte-identical::

    motionkit demo --workdir /tmp/before --jobs 1     # on the old commit
    python scripts/tree_hashes.py /tmp/before/out > before.json
    motionkit demo --workdir /tmp/after --jobs 1      # on the new commit
    python scripts/tree_hashes.py /tmp/after/out --compare before.json

``--compare`` exits 1 and lists the paths whose bytes differ (or that appear /
disappear).  Run-state files under ``.motionkit/`` (resume markers, the output
marker, the lock) are left out with ``--outputs-only``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path


def tree_hashes(folder: Path, outputs_only: bool = False) -> dict:
    hashes = {}
    for path in sorted(folder.rglob("*")):
        if not path.is_file() or path.is_symlink():
            continue
        relative = path.relative_to(folder).as_posix()
        if outputs_only and relative.startswith(".motionkit/"):
            continue
        hashes[relative] = hashlib.sha256(path.read_bytes()).hexdigest()
    return hashes


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--compare", type=Path, help="JSON written by an earlier run of this script")
    parser.add_argument("--outputs-only", action="store_true", help="leave out .motionkit/ run state")
    args = parser.parse_args(argv)
    hashes = tree_hashes(args.folder, args.outputs_only)
    if args.compare is None:
        json.dump(hashes, sys.stdout, indent=1, sort_keys=True)
        sys.stdout.write("\n")
        return 0
    before = json.loads(args.compare.read_text(encoding="utf-8"))
    if args.outputs_only:
        before = {k: v for k, v in before.items() if not k.startswith(".motionkit/")}
    differ = sorted(k for k in before.keys() | hashes.keys() if before.get(k) != hashes.get(k))
    for key in differ:
        print(f"differs: {key} (before {before.get(key, 'absent')[:12]}, now {hashes.get(key, 'absent')[:12]})")
    print(f"{len(hashes)} files, {len(differ)} differ")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
