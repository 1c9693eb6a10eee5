# Every target creates .venv itself, so the two README commands work on a
# fresh clone with nothing installed but Python 3.10+.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.hrli-installed

.PHONY: demo test test-corpus test-readme lint bench clean browser docs

# The ROS wheels pull in lark-parser 0.12 (for message generation, which works with
# lark 1.x too); it installs into the same `lark` package as lark 1.x, overwrites it
# when installed later and brings stubs that hide lark 1.x's types from mypy.  The
# last two lines remove it and put lark 1.x's files back (README, "Dependencies").
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,ros,pettingzoo]'
	$(BIN)/python -m pip uninstall --quiet --yes lark-parser
	$(BIN)/python -m pip install --quiet --force-reinstall --no-deps 'lark>=1.1.9'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/hrli compile domains/gridworld/domain.pddl domains/gridworld/problem.pddl \
	    domains/gridworld/task.ltl -o gridworld.templates.json --stats
	$(BIN)/hrli verify gridworld.templates.json

test: $(STAMP) browser
	$(BIN)/python -m pytest -q

# The corpus tests on every pair of tests/data/pddl, not only the subsets of
# `make test` (tests/data/README.md); about ten minutes on two cores.
# The README's long commands too (a full experiment, the play server, the
# simulator and ROS extras): tests/test_readme_commands.py.
test-readme: $(STAMP)
	HRLI_README_ALL=1 $(BIN)/python -m pytest -q tests/test_readme_commands.py

test-corpus: $(STAMP)
	HRLI_FULL_CORPUS=1 $(BIN)/python -m pytest -q tests/test_pddl_corpus.py \
	    tests/test_pddl_roundtrip.py tests/test_ground_corpus.py

# The browser tests of `hrli play` drive Debian's Chromium through Playwright
# (Playwright's own browser download cannot work offline).  As root with apt,
# install it; elsewhere those tests skip and say why.
browser:
	@if [ ! -x /usr/bin/chromium ] && [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "installing Debian's chromium for the browser tests"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	fi

# Seeded mutation fuzzing of every input format through the CLI (tests/fuzzing.py);
# failing inputs are kept under tests/data/fuzz/ and rerun by make test.
N ?= 2000
fuzz: $(STAMP)
	$(BIN)/python tests/fuzzing.py --cases $(N)

lint: $(STAMP)
	$(BIN)/ruff check hrli compiler solver runtime grammars domains envs tests bench
	$(BIN)/python tools/typecheck.py

# The HTML API reference (pdoc) into build/api/, which is not committed.
docs: $(STAMP)
	$(BIN)/python tools/apidocs.py

bench: $(STAMP)
	$(BIN)/python bench/parse.py
	$(BIN)/python bench/ground.py
	$(BIN)/python bench/solve.py

clean:
	rm -rf $(VENV) .mypy_cache .pytest_cache .typecheck build/api
