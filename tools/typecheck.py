"""Run mypy on the installed layout.

The package ``hrli`` maps ``hrli.compiler`` to ``compiler/`` and so on
(pyproject's package-dir), which mypy cannot follow.  This script mirrors the
mapping as a tree of symlinks under ``.typecheck/`` and checks that tree, so
module names are the real ``hrli.*`` ones.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAPPING = {
    "": "hrli",
    "grammars": "grammars",
    "compiler": "compiler",
    "solver": "solver",
    "runtime": "runtime",
    "domains": "domains",
    "envs": "envs",
}


def main() -> int:
    tree = ROOT / ".typecheck"
    if tree.exists():
        shutil.rmtree(tree)
    pkg = tree / "hrli"
    pkg.mkdir(parents=True)
    for sub, src in MAPPING.items():
        if sub == "":
            for item in (ROOT / src).iterdir():
                os.symlink(item, pkg / item.name)
        else:
            os.symlink(ROOT / src, pkg / sub)
    cmd = [
        sys.executable,
        "-m",
        "mypy",
        "--config-file",
        str(ROOT / "pyproject.toml"),
        "-p",
        "hrli",
    ]
    return subprocess.call(cmd, cwd=tree)


if __name__ == "__main__":
    sys.exit(main())
