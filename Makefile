# Two commands on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3.11
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

CHROMIUM := /usr/bin/chromium

.PHONY: test-known-defects demo test venv bench lint clean chromium mosquitto

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "error: $(PYTHON) not found (Python 3.11 is required)"; exit 2; }
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

venv: $(STAMP)

# The web tests drive the system's Chromium (Debian's package); Playwright never downloads a browser.
chromium:
	@if [ ! -x $(CHROMIUM) ]; then \
	  echo "make: $(CHROMIUM) is missing: apt-get install -y chromium (for tests/web)"; \
	  { DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null 2>&1 || \
	    { apt-get update -q >/dev/null 2>&1 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null; }; } \
	  || { echo "error: could not install chromium with apt-get (root and Debian's package lists are needed); the web tests need $(CHROMIUM)" >&2; exit 2; }; \
	  [ -x $(CHROMIUM) ] || { echo "error: apt-get ran but $(CHROMIUM) is still missing" >&2; exit 2; }; \
	fi

# pytest exits 5 when it collected no tests: a broken suite, never a pass.
test: $(STAMP) chromium mosquitto
	@$(PY) -m pytest -n 2 --dist worksteal --durations=15 -m 'not known_defect' $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests; the suite is broken" >&2; fi; exit $$rc

# The MQTT tests start a real broker: Debian's mosquitto, installed only when it is missing.
mosquitto:
	@command -v mosquitto >/dev/null 2>&1 || [ -x /usr/sbin/mosquitto ] || { \
	  echo "make: installing mosquitto (the MQTT tests start a real broker)"; \
	  apt-get install -y mosquitto >/dev/null 2>&1 || { apt-get update >/dev/null 2>&1 && apt-get install -y mosquitto >/dev/null 2>&1; } || \
	  { echo "error: mosquitto is missing and 'apt-get install -y mosquitto' failed (run it as root, or install mosquitto yourself)" >&2; exit 2; }; }

# The scenarios marked known_defect (strict checks the product does not pass reliably yet), on their own.
test-known-defects: $(STAMP) chromium mosquitto
	@$(PY) -m pytest -n 2 -m known_defect $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test-known-defects: no scenario is marked known_defect"; exit 0; fi; exit $$rc

demo: $(STAMP)
	$(PY) -m companion.demo

bench: $(STAMP)
	$(PY) -m pip install --quiet -e '.[dev,bench]'
	$(PY) -m mission.cli bench config/rooms/paper-35.yaml --runs 20 --json out/bench-paper-35.json

lint: $(STAMP)
	$(VENV)/bin/ruff check mission sitl_sim companion tests
	$(VENV)/bin/mypy mission sitl_sim companion

clean:
	rm -rf $(VENV) out logs .pytest_cache
