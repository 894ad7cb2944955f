# transfer-bench: `make demo` runs a small transfer experiment, `make test` the tests.
# Each target does the set-up it needs first (scripts/setup.sh is idempotent).
CARGO ?= cargo

.PHONY: test-sb3 setup demo test test-slurm test-python python bench lint gym-venv pybullet

setup:
	@bash scripts/setup.sh

# The main job: figure 4a of the paper (pole mass x2.5/x3/x4, TD3 and DDPG) at 1/10 of its steps.
demo: setup
	$(CARGO) build --release -p transfer-bench
	./target/release/transfer-bench run experiments/paper/fig4a.toml --scale 0.1

test: setup
	$(CARGO) test --workspace --release --no-fail-fast
	$(MAKE) test-python

# The Python package: a venv with maturin and the test tools, the wheel built, given its
# manylinux tag by auditwheel (MuJoCo's library left out: it comes from PyPI's mujoco package,
# docs/python.md "Install"), and installed.
PYVENV := python/.venv
WHEEL_DIR := target/wheels
python: setup
	bash tools/make_venv.sh python/requirements-dev.txt $(PYVENV)
	rm -rf target/wheels-raw $(WHEEL_DIR)/transfer_bench-*.whl
	CARGO_TARGET_DIR=target/python $(PYVENV)/bin/maturin build --release -m python/Cargo.toml \
		--auditwheel skip -o target/wheels-raw -i $(PYVENV)/bin/python
	PATH="$(CURDIR)/$(PYVENV)/bin:$$PATH" auditwheel repair --exclude 'libmujoco.so.*' \
		-w $(WHEEL_DIR) target/wheels-raw/transfer_bench-*.whl
	$(PYVENV)/bin/pip install --quiet --force-reinstall --no-deps $(WHEEL_DIR)/transfer_bench-*.whl

# pytest against the installed wheel (uses target/release/transfer-bench for mixed folders).
test-python: python
	$(CARGO) build --release -p transfer-bench
	cd python/tests && ../.venv/bin/python -m pytest -q -p no:cacheprovider
	bash tools/check_wheel.sh $(WHEEL_DIR)

# The Stable-Baselines3 integration with the real package, in its own cached venv (torch is
# ~5 GB; tools/make_sb3_venv.sh keeps it outside the clone, keyed by its requirements).
test-sb3: python
	venv=$$(bash tools/make_sb3_venv.sh) && test -n "$$venv" && \
	$$venv/bin/pip install --quiet --force-reinstall --no-deps $(WHEEL_DIR)/transfer_bench-*.whl && \
	cd python/tests_sb3 && $$venv/bin/python -m pytest -q -p no:cacheprovider

# The sweep on a real single-node Slurm (installs and starts it: scripts/slurm-up.sh).
test-slurm: setup
	bash scripts/slurm-up.sh
	TB_SLURM=1 $(CARGO) test --release -p transfer-bench --test slurm

bench: setup
	$(CARGO) run --release -p transfer-bench -- bench-envs
	$(CARGO) bench -p tb-agents --bench train_step
	$(CARGO) run --release -p transfer-bench -- bench-loop
	$(MAKE) python
	$(PYVENV)/bin/python python/benches/bench_step.py

lint:
	$(CARGO) fmt --all --check
	$(CARGO) clippy --workspace --all-targets -- -D warnings
	cd python && $(CARGO) fmt --check
	cd python && CARGO_TARGET_DIR=../target/python PYO3_PYTHON=$(CURDIR)/$(PYVENV)/bin/python $(CARGO) clippy --release -- -D warnings

gym-venv:
	bash tools/make_venv.sh

# The venv that `gym:` envs (PyBullet's, the paper's simulator) run in by default, outside the
# clone: ~/.cache/transfer-bench/pybullet-venv (TRANSFER_BENCH_PYTHON points elsewhere).
pybullet:
	bash tools/make_pybullet_venv.sh
