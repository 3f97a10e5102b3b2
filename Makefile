# Wrappers for people who have make; each target sets up what is missing first.
# Without make (a bare Debian): sh scripts/dev.sh run|test|docs|bench|setup
.PHONY: run test docs bench setup demo clean

run:
	sh scripts/dev.sh run $(ARGS)

test:
	sh scripts/dev.sh test $(ARGS)

docs:
	sh scripts/dev.sh docs $(ARGS)

bench:
	sh scripts/dev.sh bench $(ARGS)

setup:
	sh scripts/dev.sh setup

# Regenerate the bundled demo meshes and their picture (needs the set-up for pyvista).
demo: setup
	.venv/bin/python resources/make_demo.py --render resources/demo.png

clean:
	rm -rf out .pytest_cache build *.egg-info docs/api docs/auto_examples docs/sg_execution_times.rst
