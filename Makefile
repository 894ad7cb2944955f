# transfer-bench: `make demo` runs a small transfer experiment, `make test` the tests.
# Each target does the set-up it needs first (scripts/setup.sh is idempotent).
CARGO ?= cargo

.PHONY: setup demo test bench lint gym-venv

setup:
	@bash scripts/setup.sh

demo: setup
	$(CARGO) build --release -p transfer-bench
	./target/release/transfer-bench envs
	./target/release/transfer-bench rollout Hopper-v5 --change foot.length*=0.5 --seed 0 --actions crates/cli/tests/data/hopper_actions.json

test: setup
	$(CARGO) test --workspace --release

bench: setup
	$(CARGO) run --release -p transfer-bench -- bench-envs

lint:
	$(CARGO) fmt --all --check
	$(CARGO) clippy --workspace --all-targets -- -D warnings

gym-venv:
	bash tools/make_venv.sh
