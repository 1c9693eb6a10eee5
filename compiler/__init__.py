"""The compiler: PDDL/task front end, grounding, automaton, product, export."""

from __future__ import annotations

import lark as _lark

from hrli.errors import HrliError

# The ROS 2 wheels (extra ``ros``) require ``lark-parser`` 0.12, the old name of lark, which
# installs into the same ``lark`` package and, installed after lark 1.x, overwrites it; the
# grammars then fail deep inside lark.  Say so, with the fix, instead.
if int((_lark.__version__ or "0").split(".")[0]) < 1:
    raise HrliError(
        f"lark {_lark.__version__} is installed, but hrli's parsers need lark 1.x; the ROS 2 "
        "wheels' lark-parser 0.12 probably overwrote it. Fix: pip uninstall -y lark-parser && "
        "pip install --force-reinstall --no-deps 'lark>=1.1.9'"
    )
