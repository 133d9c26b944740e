# The two commands of the README: `make demo` (the mission on the simulated robot) and `make test`.
.PHONY: setup test demo bench clean

setup:
	@bash tools/setup.sh

test: setup
	@bash -c 'source tools/env.sh && python tools/run_tests.py'

demo: setup
	@./apes demo

clean:
	rm -rf build devel install out .ros build.log
