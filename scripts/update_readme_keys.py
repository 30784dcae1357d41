"""Rewrite README.md's scene-key tables from glpipe/keys.py.

    python scripts/update_readme_keys.py          # rewrite the <!-- keys:NAME --> sections
    python scripts/update_readme_keys.py --check  # exit 1 when they are stale, change nothing
"""
from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from glpipe.keys import update_readme  # noqa: E402 (the checkout's glpipe, installed or not)


def main(argv) -> int:
    readme = ROOT / "README.md"
    text = readme.read_text(encoding="utf-8")
    try:
        new = update_readme(text)
    except ValueError as exc:
        print(f"{readme}: {exc}", file=sys.stderr)
        return 2
    if "--check" in argv:
        if new != text:
            print(f"{readme}: the key tables are stale; run python scripts/update_readme_keys.py", file=sys.stderr)
            return 1
        return 0
    if new != text:
        # re-read just before writing: others may be editing the README's other sections
        current = readme.read_text(encoding="utf-8")
        if current != text:
            new = update_readme(current)
        readme.write_text(new, encoding="utf-8")
        print(f"{readme}: key tables updated")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
