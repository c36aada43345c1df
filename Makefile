# The inner loop's commands. `make test` while working, `make test-full` before a commit (what CI runs),
# `make smoke` to see every stage run end to end in minutes, `make study` for the study itself (DVC).
PYTHON ?= python
STAGES := rectify fetch_weights generate_masks train infer align score report

.PHONY: test test-full smoke study

test:         # the fast lane: everything but the tests marked slow
	$(PYTHON) -m pytest -q -n 2 -m "not slow"

test-full:    # the whole suite, in CI's order (.ci/run runs this)
	$(PYTHON) -m pytest -q -n 2 --dist loadgroup --randomly-seed=29

smoke:        # rectify through report on the tiny world (conf/experiment/smoke.yaml) -> results/synthetic_tiny/
	@set -e; for stage in $(STAGES); do echo "== $$stage"; $(PYTHON) -m stages.$$stage +experiment=smoke; done

study:        # the study on pipeline.datasets (conf/pipeline.yaml), cached: only what changed re-runs
	dvc repro
