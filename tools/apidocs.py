"""Build the HTML API reference with pdoc: ``make docs`` → ``build/api/index.html``.

The packages are those of ``[tool.setuptools] package-dir`` in pyproject.toml
(hrli maps its subpackages onto top-level folders, so pdoc's own walk from
``hrli`` would miss them).  ``build/`` is not committed.  A module whose
optional dependency is missing (an extra that is not installed) is left out,
and pdoc says so.  Packages that re-export names lazily (a module-level
``__getattr__``, so that importing them stays cheap) list them in ``__all__``
without holding them; pdoc cannot resolve those and would warn about each, so
those warnings are silenced: the names are documented where they are defined.
"""

from __future__ import annotations

import re
import sys
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "build" / "api"


def package_dirs() -> dict[str, str]:
    """pyproject.toml's ``package-dir``: each package name and its folder, in file order."""
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    line = re.search(r"^package-dir\s*=\s*\{(.*)\}\s*$", text, re.M)
    if line is None:
        raise SystemExit("pyproject.toml has no [tool.setuptools] package-dir")
    return dict(re.findall(r'"([\w.]+)"\s*=\s*"([\w./-]+)"', line.group(1)))


def main() -> int:
    """Render every package into :data:`OUT`."""
    import pdoc
    import pdoc.render

    unresolved = r"Found '\w+' in [\w.]+\.__all__, but it does not resolve"
    warnings.filterwarnings("ignore", message=unresolved)
    pdoc.render.configure(docformat="restructuredtext", show_source=True)
    pdoc.pdoc(*package_dirs(), output_directory=OUT)
    print(f"API reference: {OUT / 'index.html'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
