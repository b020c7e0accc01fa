# Two commands on a fresh machine: `make demo` and `make test`. Each creates .venv with a
# Python 3.12 interpreter it finds itself (override: PYTHON=/path/to/python3.12) and installs the
# project, its LeRobot integration, the simulator and the test tools editable; the second run reuses them.
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export OMP_NUM_THREADS ?= 1
export PYTHONUNBUFFERED := 1

.PHONY: install test demo bench clean

install: $(STAMP)

$(STAMP): pyproject.toml integrations/lerobot_common/pyproject.toml integrations/lerobot_pi0/pyproject.toml integrations/lerobot_pi05/pyproject.toml integrations/lerobot_smolvla/pyproject.toml sim/pyproject.toml bench/pyproject.toml sensors/lerobot_robot_ft/pyproject.toml scripts/find_python.sh
	@if ! $(BIN)/python -c 'import sys; sys.exit(sys.version_info[:2] != (3, 12))' 2>/dev/null; then \
		rm -rf $(VENV) && python=$$(scripts/find_python.sh) && echo "creating $(VENV) with $$python" && \
		$$python -m venv $(VENV); \
	fi
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[lerobot,test]" -e integrations/lerobot_common -e integrations/lerobot_pi0 -e integrations/lerobot_pi05 -e integrations/lerobot_smolvla -e sensors/lerobot_robot_ft -e sim -e "bench[ray]"
	@touch $@

test: $(STAMP)
	$(BIN)/python -m pytest; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "pytest collected no tests"; exit 0; fi; exit $$rc

demo: $(STAMP)
	$(BIN)/force-adapter-bench run demo
	$(BIN)/force-adapter-bench video demo shipped_none shipped_fvlmoe
	@echo "shipped_*: the policies in policies/, 6,000 steps on 400 episodes; none and fvlmoe: trained here for 800 steps"
	@echo "on 40 episodes, a few minutes that show the pipeline work end to end, not what the adapter reaches (README: The demo)"

bench: $(STAMP)
	$(BIN)/python benchmarks/cost.py
	$(BIN)/python benchmarks/lora_size.py
	$(BIN)/python benchmarks/sim_speed.py
	$(BIN)/python benchmarks/sim_experts.py --episodes 50 --variants all --workers 2
	$(BIN)/python benchmarks/sim_stability.py --episodes 500 --workers 2
	$(BIN)/python benchmarks/ft_sensor_read.py

clean:
	rm -rf $(VENV) .pytest_cache
