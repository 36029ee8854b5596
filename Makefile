# The two commands a new user needs: `make demo` and `make test`. Each builds .venv when missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
SHARED := ../shared

.PHONY: demo test bench lint clean

# make test runs the knowledge-base suite on PostgreSQL too, on a throwaway server on loopback
# (tools/with-postgres) where this machine has one; elsewhere that half skips, saying so.

$(BIN)/ontogeny: pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(BIN)/ontogeny

demo: $(BIN)/ontogeny
	$(BIN)/ontogeny demo --out out

lint: $(BIN)/ontogeny
	$(BIN)/ruff check .

test: $(BIN)/ontogeny lint
	@if [ -f $(SHARED)/tools/check_layers.py ]; then \
		$(BIN)/python $(SHARED)/tools/check_layers.py; \
	else \
		echo "note: $(SHARED)/tools/check_layers.py is absent; layering check skipped"; \
	fi
	tools/with-postgres $(BIN)/python -m pytest -q

bench: $(BIN)/ontogeny
	$(BIN)/python bench/bench_sim.py
	$(BIN)/python bench/perception.py
	$(BIN)/python bench/bench_kb.py
	$(BIN)/python bench/bench_replay.py

# numba's cache (*.nbi, *.nbc) does not see a change in a function another one calls or inlines
clean:
	rm -rf $(VENV) out ontogeny.db ontogeny.db-* .pytest_cache .ruff_cache
	find . -path ./$(VENV) -prune -o \( -name '*.nbi' -o -name '*.nbc' \) -print | xargs rm -f
