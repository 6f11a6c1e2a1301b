# The study's front door: `make study` (the whole study, default resolution) and
# `make test` (the test suite, smoke resolution). Both install what they need.
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help

# Debian's interpreter: the python3 first on PATH on these machines lacks the packages.
PY := /usr/bin/python3
YADE := yade -n -x
JOBS ?= 2
# Where the sweeps run: local (yade-batch here) or slurm (a SLURM job array per table; docs/cluster.md).
ENGINE ?= local
DEBS := yade python3-numpy python3-scipy python3-pandas python3-matplotlib python3-pytest python3-pytest-xdist python3-venv python3-hypothesis
RESULTS := results
# Run names and summary paths: analysis/layout.py, which reads the run names from the sweep tables. Expanded
# when a recipe runs (after deps has installed python3), and a make error if it answers nothing. It needs only
# the standard library, so any python3 serves (PY may be a stand-in: tests/test_study_schedule.py).
# Each question is asked once per make process (a recipe may name the same run list several times); `$\` at a
# line's end joins it to the next without a space (an answer is a run name: run_name=$(RATE_FAST_RUN)).
layout = $(or $(layout_answer.$(subst $(space),_,$(1))),$(eval layout_answer.$(subst $(space),_,$(1)) := \
    $(or $(shell python3 -m analysis.layout $(1)),$(error python3 -m analysis.layout $(1) answered nothing)))$\
    $(layout_answer.$(subst $(space),_,$(1))))
space := $(subst ,, )

.PHONY: help deps test study study-steps specimen resistance thickness speed speed-seeds loop report bed beds resistance-rate resistance-rate-seeds calibrate-specimen calibrate-resistance biaxial bed-check bench pulse-reflection residual-survey calibrate-bayes gl-venv mutation mut-venv mutation-yade mutation-blind lab-curve loads smoke-bed-fixture shipped-beds study-beds clean

help:
	@echo "make study               whole study at default resolution: results/ and figures"
	@echo "make study ENGINE=slurm  the same on a SLURM cluster (docs/cluster.md)"
	@echo "make test                the test suite (smoke resolution)"
	@echo "make specimen            uniaxial compression of the asphalt specimen (default resolution; BOND_LAW=cpm: Cpm damage bonds)"
	@echo "make resistance          longitudinal ballast resistance of a sleeper, pushed at the paper's 1 mm/s (default resolution; 45-60 min)"
	@echo "make resistance-rate     a faster push (RATE_FAST, 0.02 m/s) against the 1 mm/s one: same curve within 2 %?"
	@echo "make resistance-rate-seeds  the same over three packings: the rate effect with its 95 % interval (~1 h 10 min on 2 cores)"
	@echo "make thickness           Eq. 2 sleeper load on 8/16/24 cm asphalt beds (Table 4, Figures 12-14); ASPHALT_MODULUS=dynamic: the layer at 10 Hz"
	@echo "make speed               80/120/160 km/h sleeper loads on the 16 cm bed (Figure 16); ASPHALT_MODULUS=dynamic as for thickness"
	@echo "make speed-seeds         the speed study on two more packings: spectrum peak and centroid with their spread (~30 min)"
	@echo "make biaxial             plane biaxial test of the bed's ballast alone at 10/30/90 kPa (default resolution; ~5 min on 2 cores)"
	@echo "make biaxial BIAXIAL_ROLLING=0 BIAXIAL_EXPERIMENT=biaxial-rr0   the same with another rolling resistance (etaRoll)"
	@echo "make loop                specimen, resistance, track: residual vs measured -> effect -> mechanism switch calibrated -> error before/after (LOOP_STAGES mechanisms, one after another)"
	@echo "make report              report/index.html and report/summary.md: the paper's numbers beside ours"
	@echo "make bed                 build, settle and draw the 16 cm bed (Figure 9)"
	@echo "make beds                the study's 8/16/24 cm beds (shipped, or settled side by side and cached), each drawn and checked"
	@echo "make bed-check           the bed's own check (sleepers level and seated, crib, ballast at rest) on the shipped beds"
	@echo "make calibrate-specimen  recalibrate the specimen bond parameters against the lab curve (BOND_LAW=cohfrict|cpm, as make specimen)"
	@echo "make calibrate-resistance  recalibrate the ballast contact friction against the in-situ resistance curve"
	@echo "make calibrate-bayes     GrainLearning calibration of EXPERIMENT (specimen|resistance|track) at RESOLUTION (default): results/calibration/<experiment>/ (GL_SAMPLES, GL_ITERATIONS; makes .venv-gl)"
	@echo "make residual-survey     how often analysis residual answers right on synthetic records (SURVEY_DRAWS per cell, default 200; results/residual_survey.json)"
	@echo "make mutation            mutmut over analysis/ loads/ calibration/ against the tests that need no YADE (MUTATE=loads/ for one part; results/mutation.json; makes .venv-mut; hours on one core)"
	@echo "make mutation-yade       one-line mutations of the YADE-side code against their tests (results/mutation_yade.json; ~6 min)"
	@echo "make mutation-blind      the blind survey: one-line mutations chosen without reading the tests, in a random order (results/mutation_blind.json; hours)"
	@echo "make bench               speed figures (printed, and written to results/bench.json; BENCH_PARTS=thickness_sweep runs one part)"
	@echo "make lab-curve           rebuild the reference curves from the paper's published fits"
	@echo "make loads               regenerate the synthesized 80/120/160 km/h load files"
	@echo "make pulse-reflection    the boundary's reflected energy, long and short pulses: results/pulse_reflection/summary.json"
	@echo "make study-beds          settle the study's 8/16/24 cm beds again (after a change to the bed builder) into calibration/bed/settled (~1 h)"
	@echo "make study FRESH_BEDS=1  the study without the shipped settled beds (settles them: +~1 h)"
	@echo "make smoke-bed-fixture   settle the tests' smoke bed again (after a change to the bed builder) into tests/fixtures/smoke_bed"
	@echo "make deps                install Debian's yade and python packages if missing (needs root)"

# Installs only what is missing; on a machine that has everything it is a no-op. A second make started while
# the first is installing waits for dpkg's lock (up to 10 min) instead of failing on it.
APT := apt-get -o DPkg::Lock::Timeout=600
deps:
	@missing=$$(for p in $(DEBS); do dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q 'install ok installed' || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing:" $$missing; \
	  if [ "$$(id -u)" != 0 ]; then echo "error: need root to apt-get install $$missing" >&2; exit 1; fi; \
	  $(APT) update -qq; \
	  DEBIAN_FRONTEND=noninteractive $(APT) install -y -qq $$missing >/dev/null; \
	fi

# The suite runs on JOBS workers (pytest-xdist), one test module per worker at a time, so that a
# module's shared runs stay in one process; the committed smoke bed (tests/fixtures/smoke_bed) is
# loaded once for every worker (tests/conftest.py). --durations prints where the time went.
test: deps
	-@$(MAKE) --no-print-directory gl-venv  # GrainLearning's venv, for its test; the suite says so if it cannot be made
	YADE_REQUIRED=1 $(PY) -m pytest -q -n $(JOBS) --dist loadscope --durations=15 tests

# make study runs its steps side by side on one pool of JOBS model slots (lib/batch/slots.py): every yade run of
# every step waits for a slot before it builds its model, so no core idles while a step's last run finishes
# (one step after the other, each step's last run ran beside an idle slot). A step starts when the
# steps it needs are done: resistance, thickness, speed and the loop after beds (which loads the shipped
# 8/16/24 cm beds, or settles them with FRESH_BEDS=1 or when they are stale); the loop of each experiment
# (its own process) after the run it starts from (the resistance loop's is its own 0.02 m/s push, so it
# does not wait for the 1 mm/s one); the rate check (the two seed-1 pushes compared) after both; report
# last. A free slot goes to the waiting run with the longest chain of runs still ahead of it
# (STUDY_PRIORITY_<step>, lower first): the 1 mm/s resistance push (45-60 min, the study's critical path)
# and the resistance loop, the 16 cm track row and its loop, the specimen seeds, the speed rows, and last
# the specimen's loop, whose short runs fill the end. Each step's lines are prefixed with its name. The wall time
# and where the beds came from go to results/study_wall_time.json (make bench reports it).
STUDY_TARGETS := specimen beds resistance thickness speed loop resistance-rate report
# runs a step's sweep or loop starts at once (they queue for the pool's slots): the largest table's rows
STUDY_QUEUE := 4
STUDY_STEPS := $(addprefix study.,$(patsubst loop,loop.specimen loop.resistance loop.track,$(STUDY_TARGETS)))
STUDY_PRIORITY_beds := 0
STUDY_PRIORITY_resistance := 0
STUDY_PRIORITY_loop.resistance := 0
STUDY_PRIORITY_thickness := 1
STUDY_PRIORITY_loop.track := 1
STUDY_PRIORITY_specimen := 2
STUDY_PRIORITY_loop.specimen := 4
STUDY_PRIORITY_speed := 3
STUDY_MAKE_loop.specimen := loop LOOP_EXPERIMENTS=specimen
STUDY_MAKE_loop.resistance := loop LOOP_EXPERIMENTS=resistance
STUDY_MAKE_loop.track := loop LOOP_EXPERIMENTS=track
study_step = $(filter study.$(1),$(STUDY_STEPS))
study: deps
	@start=$$(date +%s); rm -rf $(RESULTS)/.slots; mkdir -p $(RESULTS)/.slots; \
	STUDY_SLOTS=$(abspath $(RESULTS))/.slots:$(JOBS) $(MAKE) --no-print-directory -j study-steps; \
	$(PY) -c "import glob,json,sys; json.dump({'wall_time_s': float(sys.argv[1]), 'targets': sys.argv[2], \
	    'schedule': 'steps side by side on a pool of slots (lib/batch/slots.py)', 'slots': int(sys.argv[4]), \
	    'beds_loaded_from_cache': {p.split('/')[-2]: json.load(open(p))['from_cache'] for p in sorted(glob.glob('$(RESULTS)/bed/*/bed.json'))}, \
	    'shipped_beds_used': not sys.argv[3]}, open('$(RESULTS)/study_wall_time.json', 'w'))" $$(( $$(date +%s) - start )) "$(STUDY_TARGETS)" "$(FRESH_BEDS)" "$(JOBS)"
	@echo "study done: see $(RESULTS)/ and report/index.html"

study-steps: $(STUDY_STEPS)
study.resistance study.thickness study.speed study.loop.resistance study.loop.track: $(call study_step,beds)
study.loop.specimen: $(call study_step,specimen)
study.resistance-rate: $(call study_step,resistance) $(call study_step,loop.resistance)
study.loop.track: $(call study_step,thickness)
study.report: $(filter-out study.report,$(STUDY_STEPS))
# not .PHONY (make skips pattern rules for phony targets); no file of these names is ever made
study.%:
	@STUDY_SLOT_PRIORITY=$(or $(STUDY_PRIORITY_$*),5) $(MAKE) --no-print-directory $(or $(STUDY_MAKE_$*),$*) \
	    JOBS=$(STUDY_QUEUE) 2>&1 | sed -u 's/^/[$*] /'

# Four packings (seeds) at default resolution as parallel single-thread jobs; the
# sweep fails if any row failed. Their mean and spread: results/specimen/summary.json; how far that
# spread alone keeps one run's R^2 from the laboratory curve: results/specimen/scatter.json.
SPECIMEN_KEYS := peak_stress_MPa strain_at_peak r2_pre_peak r2_post_peak post_peak_exponent_m secant_modulus_at_half_peak_MPa \
	n_fine n_coarse wall_time_s steps inertial_number_at_peak particle_steps_per_s
# BOND_LAW=cpm runs them with Cpm's damage bonds and their own calibration (lib/specimen.py).
BOND_LAW ?= cohfrict
SPECIMEN_CALIBRATION_cohfrict := calibration/specimen/parameters.json
SPECIMEN_CALIBRATION_cpm := calibration/specimen/parameters_cpm.json
specimen: deps
	$(PY) -m lib.batch.sweep yade_scripts/specimen.table yade_scripts/specimen.py --experiment specimen \
	    --results $(RESULTS) --jobs $(JOBS) --engine $(ENGINE) resolution="'default'" \
	    bond_law="'$(BOND_LAW)'" calibration="'$(SPECIMEN_CALIBRATION_$(BOND_LAW))'"
	$(PY) -m analysis aggregate $(RESULTS)/specimen --runs $(call layout,runs specimen) --keys $(SPECIMEN_KEYS) \
	    --out $(RESULTS)/specimen/summary.json
	$(PY) -m analysis specimen-scatter $(foreach r,$(call layout,runs specimen),$(RESULTS)/specimen/$(r)/series.csv) \
	    --reference calibration/specimen/lab_curve.csv --out $(RESULTS)/specimen/scatter.json \
	    --summary $(RESULTS)/specimen/summary.json

RESISTANCE_KEYS := Q0_kN B Z C N r2_fit r2_vs_measured rmse_vs_measured_kN correlation_vs_measured ballast_friction peak_resistance_kN resistance_at_2mm_kN inertial_number_push \
	n_ballast n_asphalt n_subgrade wall_time_s particle_steps_per_s
resistance: deps shipped-beds
	$(PY) -m lib.batch.sweep yade_scripts/resistance.table yade_scripts/resistance.py --experiment resistance \
	    --results $(RESULTS) --jobs $(JOBS) --engine $(ENGINE) resolution="'default'"
	$(PY) -m analysis aggregate $(RESULTS)/resistance --runs $(call layout,runs resistance) --keys $(RESISTANCE_KEYS) \
	    --out $(RESULTS)/resistance/summary.json

# Would a faster push do? make resistance's 1 mm/s run against the same bed pushed at RATE_FAST (m/s; the
# loop's screening push seed1-push0.02: in make study the loop has made it; made here if missing), compared after
# a 0.5 mm running mean (stick-slip): results/resistance/rate_check.json.
RATE_FAST ?= 0.02
RESISTANCE_RUN = $(firstword $(call layout,runs resistance))
RATE_FAST_RUN = $(call layout,push-run $(RESISTANCE_RUN) $(RATE_FAST))
resistance-rate: deps shipped-beds
	@test -f $(RESULTS)/resistance/$(RESISTANCE_RUN)/series.csv || $(MAKE) --no-print-directory resistance
	@mkdir -p $(RESULTS)/resistance
	@test -f $(RESULTS)/resistance/$(RATE_FAST_RUN)/series.csv || \
	    $(YADE) yade_scripts/resistance.py resolution=default seed=1 push_speed_m_s=$(RATE_FAST) \
	    run_name=$(RATE_FAST_RUN) results_dir=$(RESULTS)
	$(PY) -m analysis resistance-rate $(RESULTS)/resistance/$(RATE_FAST_RUN)/series.csv \
	    $(RESULTS)/resistance/$(RESISTANCE_RUN)/series.csv --json > $(RESULTS)/resistance/rate_check.json.tmp
	mv $(RESULTS)/resistance/rate_check.json.tmp $(RESULTS)/resistance/rate_check.json
	@cat $(RESULTS)/resistance/rate_check.json

# The same test over three packings: make resistance-rate's seed-1 pair (made if missing) and
# resistance_rate_seeds.table's seeds 2 and 3 at 1 mm/s and 0.02 m/s on the beds of speed_beds.table; rows
# with a valid result are not run again (~1 h 10 min on 2 cores after make study, +20 min for the beds).
# Mean level difference with its 95 % interval, equivalent within 2 % or not: results/resistance/rate_seeds.json.
RATE_SEED_FAST := 0.02
RATE_SEED_RUNS = $(call layout,runs resistance_rate_seeds)
resistance-rate-seeds: deps shipped-beds
	$(MAKE) --no-print-directory resistance-rate RATE_FAST=$(RATE_SEED_FAST)
	$(PY) -m lib.batch.sweep yade_scripts/speed_beds.table yade_scripts/bed.py --experiment bed \
	    --results $(RESULTS) --jobs $(JOBS) --engine $(ENGINE) --rows missing resolution="'default'"
	$(PY) -m lib.batch.sweep yade_scripts/resistance_rate_seeds.table yade_scripts/resistance.py --experiment resistance \
	    --results $(RESULTS) --jobs $(JOBS) --engine $(ENGINE) --rows missing resolution="'default'"
	$(PY) -m analysis resistance-rate-seeds \
	    --fast $(foreach r,$(call layout,push-run $(RESISTANCE_RUN) $(RATE_SEED_FAST)) $(filter %-push$(RATE_SEED_FAST),$(RATE_SEED_RUNS)),$(RESULTS)/resistance/$(r)/series.csv) \
	    --slow $(foreach r,$(RESISTANCE_RUN) $(filter-out %-push$(RATE_SEED_FAST),$(RATE_SEED_RUNS)),$(RESULTS)/resistance/$(r)/series.csv) \
	    --out $(RESULTS)/resistance/rate_seeds.json --figure $(RESULTS)/resistance/rate_seeds.png

# The sweeps run as parallel single-thread yade jobs; a failed row fails the target.
# ASPHALT_MODULUS=dynamic (thickness, speed): the asphalt layer at its 10 Hz modulus (lib/asphalt_dynamic.py, ~5x
# the steps), into results/thickness_dynamic, results/speed_dynamic; the study's baseline: the layer as settled.
ASPHALT_MODULUS ?= quasi_static
THICKNESS_EXPERIMENT ?= $(if $(filter dynamic,$(ASPHALT_MODULUS)),thickness_dynamic,thickness)
thickness: deps shipped-beds
	$(PY) -m lib.batch.sweep yade_scripts/thickness.table yade_scripts/track.py --experiment $(THICKNESS_EXPERIMENT) \
	    --results $(RESULTS) --jobs $(JOBS) --engine $(ENGINE) resolution="'default'" experiment="'$(THICKNESS_EXPERIMENT)'" \
	    asphalt_modulus="'$(ASPHALT_MODULUS)'"
	$(PY) -m analysis summarize-thickness $(RESULTS)/$(THICKNESS_EXPERIMENT) --runs $(call layout,runs thickness) \
	    --out $(RESULTS)/$(THICKNESS_EXPERIMENT)/summary.json

SPEED_RUNS = $(call layout,runs speed)
SPEED_EXPERIMENT ?= $(if $(filter dynamic,$(ASPHALT_MODULUS)),speed_dynamic,speed)
speed: deps shipped-beds
	$(PY) -m lib.batch.sweep yade_scripts/speed.table yade_scripts/track.py --experiment $(SPEED_EXPERIMENT) \
	    --results $(RESULTS) --jobs $(JOBS) --engine $(ENGINE) resolution="'default'" experiment="'$(SPEED_EXPERIMENT)'" \
	    asphalt_modulus="'$(ASPHALT_MODULUS)'"
	$(PY) -m analysis summarize-speed $(RESULTS)/$(SPEED_EXPERIMENT) --runs $(SPEED_RUNS) \
	    --out $(RESULTS)/$(SPEED_EXPERIMENT)/summary.json

# The speed study over three packings of the 16 cm bed: make speed's seed-1 rows (run if missing) and
# speed_seeds.table's seeds 2 and 3, whose beds speed_beds.table settles first (side by side, so that no two
# track rows settle the same bed). Per speed: the spectrum's peak and centroid, mean and spread, and whether
# each rises with speed beyond the scatter: results/speed_seeds/summary.json. Not part of make study (cost).
SPEED_SEED_RUNS = $(call layout,runs speed_seeds)
speed-seeds: deps shipped-beds
	@(for r in $(SPEED_RUNS); do test -f $(RESULTS)/speed/$$r/summary.json || exit 1; done) \
	    || $(MAKE) --no-print-directory speed
	$(PY) -m lib.batch.sweep yade_scripts/speed_beds.table yade_scripts/bed.py --experiment bed \
	    --results $(RESULTS) --jobs $(JOBS) --engine $(ENGINE) resolution="'default'"
	$(PY) -m lib.batch.sweep yade_scripts/speed_seeds.table yade_scripts/track.py --experiment speed_seeds \
	    --results $(RESULTS) --jobs $(JOBS) --engine $(ENGINE) resolution="'default'" experiment="'speed_seeds'"
	$(PY) -m analysis summarize-speed-seeds --runs $(addprefix $(RESULTS)/speed/,$(SPEED_RUNS)) \
	    $(addprefix $(RESULTS)/speed_seeds/,$(SPEED_SEED_RUNS)) --out $(RESULTS)/speed_seeds/summary.json

# The bed's ballast alone in a plane biaxial test (issue 25): biaxial.table's three confining stresses as
# parallel single-thread jobs, with the bed's contact law and calibration (its rolling resistance, if it has
# one). BIAXIAL_ROLLING sets the rolling resistance (etaRoll, 0 = none) instead; another value wants another
# BIAXIAL_EXPERIMENT, the results' folder. Peak, 10 % and dilatancy angles by confinement:
# results/<BIAXIAL_EXPERIMENT>/summary.json. Not part of make study.
BIAXIAL_EXPERIMENT ?= biaxial
BIAXIAL_ROLLING ?=
BIAXIAL_RUNS = $(call layout,runs biaxial)
biaxial: deps
	$(PY) -m lib.batch.sweep yade_scripts/biaxial.table yade_scripts/biaxial.py --experiment $(BIAXIAL_EXPERIMENT) \
	    --results $(RESULTS) --jobs $(JOBS) --engine $(ENGINE) resolution="'default'" \
	    experiment="'$(BIAXIAL_EXPERIMENT)'" $(if $(BIAXIAL_ROLLING),rolling_resistance=$(BIAXIAL_ROLLING))
	$(PY) -m analysis summarize-biaxial $(RESULTS)/$(BIAXIAL_EXPERIMENT) --runs $(BIAXIAL_RUNS) \
	    --out $(RESULTS)/$(BIAXIAL_EXPERIMENT)/summary.json --json

# Close the loop for the specimen, the resistance and the track: baseline vs measured -> residual effect ->
# each candidate mechanism's switch calibrated on the model (LOOP_RUNS Gauss-Newton reruns after its scan)
# -> the best by BIC -> error before/after. results/loop/{summary.json,<experiment>.json,<experiment>.png}.
LOOP_RUNS ?= 1
LOOP_STAGES ?= 2
loop: deps shipped-beds
	$(PY) -m calibration.loop --results $(RESULTS) --jobs $(JOBS) --max-runs $(LOOP_RUNS) --stages $(LOOP_STAGES) \
	    $(if $(LOOP_EXPERIMENTS),--experiments $(LOOP_EXPERIMENTS))

# The reproduction report from whatever results/ holds (a missing result is shown as missing).
report:
	$(PY) -m analysis.report --results $(RESULTS) --out report

bed: deps shipped-beds
	$(YADE) yade_scripts/bed.py resolution=default run_name=default-t16cm

# The bed's own check (lib/bed_check.py: tilt, base contacts at rest and under 370 kPa, zones, the ballast
# at rest) on each shipped bed -> results/bed_check/<bed file>.json; fails if one misses a bound (~1 min a bed).
bed-check: deps
	@mkdir -p $(RESULTS)/bed_check; rc=0; for f in $(SETTLED_BEDS)/bed-default-*.yade.gz; do \
	  out=$(RESULTS)/bed_check/$$(basename $$f .yade.gz).json; \
	  $(YADE) yade_scripts/bed_check.py bed_file=$$f > $$out.tmp 2> $$out.log && echo "$$f: passed" \
	    || { rc=$$?; echo "$$f: MISSED (rc $$rc):"; grep '^bed_check:' $$out.log || tail -3 $$out.log; }; \
	  tail -n 1 $$out.tmp > $$out && rm -f $$out.tmp; done; exit $$rc

# The study's three beds (yade_scripts/beds.table) built, settled and cached as parallel jobs, each drawn
# and described in results/bed/<row>/ (Figure 9); a bed already in the cache (the shipped ones) is only
# loaded and drawn.
beds: deps shipped-beds
	$(PY) -m lib.batch.sweep yade_scripts/beds.table yade_scripts/bed.py --experiment bed \
	    --results $(RESULTS) --jobs $(JOBS) --engine $(ENGINE) resolution="'default'"

# The settled smoke bed that the tests load instead of settling it (~8 min) in every session. Its cache
# key holds the bed builder's code (lib/bed_key.py: not its comments), so after a change to the builder
# the tests settle a bed themselves and fail test_the_committed_smoke_bed_carries_this_codes_cache_key
# until this is run and its files committed. The arguments are read from tests/conftest.py's SMOKE_BED_ARGS;
# the run's params.json (parameters, versions, host, date) is kept as provenance.json beside the bed.
SMOKE_BED_FIXTURE := tests/fixtures/smoke_bed
SMOKE_BED_ARGS = $(shell cd tests && $(PY) -c "from conftest import SMOKE_BED_ARGS; print(*SMOKE_BED_ARGS)")
smoke-bed-fixture: deps
	@[ -n "$(SMOKE_BED_ARGS)" ] || { echo "error: cannot read SMOKE_BED_ARGS from tests/conftest.py" >&2; exit 1; }
	rm -rf $(SMOKE_BED_FIXTURE).new && mkdir -p $(SMOKE_BED_FIXTURE).new
	env -u YADE_BATCH $(YADE) yade_scripts/bed.py $(SMOKE_BED_ARGS) cache_dir=$(CURDIR)/$(SMOKE_BED_FIXTURE).new \
	    results_dir=$(CURDIR)/$(SMOKE_BED_FIXTURE).new/results run_name=b
	mv $(SMOKE_BED_FIXTURE).new/results/bed/b/params.json $(SMOKE_BED_FIXTURE).new/provenance.json
	mv $(SMOKE_BED_FIXTURE).new/results/bed/b/bed.json $(SMOKE_BED_FIXTURE).new/bed.json
	rm -rf $(SMOKE_BED_FIXTURE).new/results $(SMOKE_BED_FIXTURE)/bed-smoke-* $(SMOKE_BED_FIXTURE)/provenance.json $(SMOKE_BED_FIXTURE)/bed.json
	mkdir -p $(SMOKE_BED_FIXTURE) && mv $(SMOKE_BED_FIXTURE).new/* $(SMOKE_BED_FIXTURE)/ && rmdir $(SMOKE_BED_FIXTURE).new
	@ls -l $(SMOKE_BED_FIXTURE)

# The study's three default beds, settled and shipped (calibration/bed/settled, its README): copied into the
# cache, where the scripts find them by their cache key, so that make study loads them instead of settling
# them (~1 h on 2 cores). A file already in the cache is kept. A shipped bed made by other code (another
# builder code, YADE, numpy, architecture) has another key and is never loaded: the bed is settled anew.
# FRESH_BEDS=1 leaves them out. Copied, then renamed: make study's steps may run this side by side.
SETTLED_BEDS := calibration/bed/settled
shipped-beds:
ifndef FRESH_BEDS
	@mkdir -p results/cache; for f in $(SETTLED_BEDS)/bed-default-*; do \
	  [ -e "$$f" ] && [ ! -e "results/cache/$${f##*/}" ] && cp "$$f" "results/cache/.$${f##*/}.$$$$" && \
	  mv -f "results/cache/.$${f##*/}.$$$$" "results/cache/$${f##*/}"; done; true
endif

# Settle the shipped beds again (after a change to the bed builder; test_the_shipped_study_beds_carry_this_codes_cache_key
# fails until then): beds.table with an empty cache, each row's params.json kept as provenance-<row>.json.
study-beds: deps
	rm -rf $(SETTLED_BEDS).new && mkdir -p $(SETTLED_BEDS).new
	$(PY) -m lib.batch.sweep yade_scripts/beds.table yade_scripts/bed.py --experiment bed --results $(CURDIR)/$(SETTLED_BEDS).new/results \
	    --jobs $(JOBS) resolution="'default'" cache_dir="'$(CURDIR)/$(SETTLED_BEDS).new'"
	for row in $(call layout,runs bed); do \
	  mv $(SETTLED_BEDS).new/results/bed/$$row/params.json $(SETTLED_BEDS).new/provenance-$$row.json; \
	  mv $(SETTLED_BEDS).new/results/bed/$$row/bed.json $(SETTLED_BEDS).new/bed-$$row.json; done
	rm -rf $(SETTLED_BEDS).new/results $(SETTLED_BEDS)/bed-default-* $(SETTLED_BEDS)/provenance-* $(SETTLED_BEDS)/bed-t*.json
	mv $(SETTLED_BEDS).new/* $(SETTLED_BEDS)/ && rmdir $(SETTLED_BEDS).new
	@ls -l $(SETTLED_BEDS)

calibrate-specimen: deps
	$(PY) -m calibration.specimen.calibrate --bond-law $(BOND_LAW)

# The ballast's contact friction against the in-situ resistance curve (default resolution, ~15 min).
calibrate-resistance: deps shipped-beds
	$(PY) -m calibration.resistance.calibrate --results $(RESULTS)

# Regenerate the reference curves rebuilt from the paper's published fits, and the synthesized loads.
lab-curve:
	$(PY) -m calibration.specimen.lab_curve
	$(PY) -m calibration.resistance.insitu_curve
	$(PY) -m calibration.track.table4

loads:
	$(PY) -m loads data

# The boundary's reflection (issue 25 item 5): yade_scripts/pulse_reflection.table's long (40 Hz) and short
# (~1.1 kHz) pulses onto the bare wall, the bed's old band and the track runs' viscous-spring boundary (a few
# seconds each); results/pulse_reflection/summary.json (analysis/boundary.py), failing when the viscous-spring
# boundary sends back more than its bound. The table's columns are the script's parameters, a row's words its
# arguments (yade_scripts/pulse_reflection.table yade_scripts/pulse_reflection.py; analysis.layout row-args).
PULSE_BOUNDARY_rigid := boundary_damping=0
PULSE_BOUNDARY_bands := boundary_damping=0.8
PULSE_BOUNDARY_viscous_spring := boundary_damping=0.8 viscous_spring=True
pulse-reflection: deps
	@mkdir -p $(RESULTS)/pulse_reflection
	@set -e; for pulse in $(call layout,runs pulse_reflection); do \
	  args=$$(python3 -m analysis.layout row-args pulse_reflection $$pulse); \
	  for b in rigid bands viscous_spring; do \
	    case $$b in rigid) extra="$(PULSE_BOUNDARY_rigid)";; bands) extra="$(PULSE_BOUNDARY_bands)";; \
	      *) extra="$(PULSE_BOUNDARY_viscous_spring)";; esac; \
	    log=$(RESULTS)/pulse_reflection/$$pulse-$$b.log; \
	    $(YADE) yade_scripts/pulse_reflection.py $$args $$extra pulse_shape='"sine_cycle"' \
	      out_json=$(abspath $(RESULTS))/pulse_reflection/$$pulse-$$b.json > $$log 2>&1 || { cat $$log >&2; exit 1; }; \
	    grep '^pulse_reflection:' $$log; \
	  done; done
	$(PY) -m analysis summarize-pulses $(RESULTS)/pulse_reflection --out $(RESULTS)/pulse_reflection/summary.json

# BENCH_PARTS picks some of lib.batch.bench's parts (e.g. make bench BENCH_PARTS=thickness_sweep); unset, all of them
bench: deps shipped-beds
	$(PY) -m lib.batch.bench --results $(RESULTS) $(if $(BENCH_PARTS),--parts $(BENCH_PARTS))

# GrainLearning (the DEM community's Bayesian calibration) in its own venv, with the system site packages so that
# Debian's numpy, scipy and pandas are used (calibration/grainlearning.py; its version: calibration/grainlearning-requirements.txt)
GL_VENV := .venv-gl
EXPERIMENT ?= specimen
RESOLUTION ?= default
GL_SAMPLES ?= 10
GL_ITERATIONS ?= 3
gl-venv: $(GL_VENV)/.made
$(GL_VENV)/.made: calibration/grainlearning-requirements.txt
	rm -rf $(GL_VENV)
	$(PY) -m venv --system-site-packages $(GL_VENV)
	$(GL_VENV)/bin/pip install -q -r calibration/grainlearning-requirements.txt
	touch $@
calibrate-bayes: deps gl-venv shipped-beds
	$(GL_VENV)/bin/python -m calibration.grainlearning --experiment $(EXPERIMENT) --resolution $(RESOLUTION) \
	    --samples $(GL_SAMPLES) --iterations $(GL_ITERATIONS) --jobs $(JOBS) --results $(RESULTS)

# The residual analysis on records of known content: noise alone, one or two catalogue effects, an effect
# outside the catalogue, each under white, AR(1), heteroscedastic and outlier-ridden noise (docs/loop.md)
SURVEY_DRAWS ?= 200
residual-survey: deps
	$(PY) -m analysis residual-survey --draws $(SURVEY_DRAWS) --jobs $(JOBS) --out $(RESULTS)/residual_survey.json

# mutmut (a pinned 3.x from PyPI, in .venv-mut with the system site packages) over MUTATE (packages or files
# of analysis/, loads/, calibration/) against the tests that import or run them, -m "not yade", on one core
# (not in CI): tests/tools/mutation.py runs it in a scratch copy (results/mutation-work) and writes the
# score per module to results/mutation.json; docs/testing.md gives the measured figures.
MUT_VENV := .venv-mut
MUTATE ?= analysis/ loads/ calibration/
MUTATION_ARGS ?=  # --rerun-survivors: after adding tests, rerun the last run's survivors only
mut-venv: $(MUT_VENV)/.made
$(MUT_VENV)/.made: tests/tools/mutation-requirements.txt
	rm -rf $(MUT_VENV)
	$(PY) -m venv --system-site-packages $(MUT_VENV)
	$(MUT_VENV)/bin/pip install -q -r tests/tools/mutation-requirements.txt
	touch $@
mutation: deps mut-venv
	$(MUT_VENV)/bin/python tests/tools/mutation.py --paths $(MUTATE) --max-children 1 --out $(RESULTS)/mutation.json $(MUTATION_ARGS)

# One-line mutations of the YADE-side code and decision points against the tests that touch them (not in CI;
# ~6 min on 2 cores): tests/tools/yade_mutations.py, docs/testing.md
mutation-yade: deps
	$(PY) tests/tools/yade_mutations.py --out $(RESULTS)/mutation_yade.json

# The blind survey (issue 31; not in CI; hours on 2 cores): tests/tools/blind_mutations.json, chosen by a reviewer
# who read only the code, each run against the tests a rule says touch it (tests/tools/blind_survey.py)
mutation-blind: deps
	mkdir -p $(RESULTS) && $(PY) tests/tools/blind_survey.py --shuffle 1 --jobs $(JOBS) --out $(RESULTS)/mutation_blind.json

clean:
	rm -rf $(RESULTS) report
