# The README's two commands: `make showcase` and `make test`. Both set themselves up first.
BIN := .venv/bin
STAMP := .venv/.installed

.PHONY: setup showcase test bench clean

$(STAMP): pyproject.toml scripts/setup.sh
	bash scripts/setup.sh

setup: $(STAMP)

showcase: $(STAMP)
	$(BIN)/glpipe render scenes/showcase.toml -o out/showcase.png
	@echo "wrote out/showcase.png"

test: $(STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_gpu.py

clean:
	rm -rf .venv out test-output
