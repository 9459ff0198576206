# Reproduction targets; included from the main Makefile (which defines PY and STAMP).
#   make figure-9 [SCALE=paper|smoke] [JOBS=N] [SIM=tcp://hostA:23000,tcp://hostB:23000]
# Finished runs under results/runs/ (results/smoke/runs/ for SCALE=smoke) are reused and
# cut-off ones resumed, so an interrupted target is simply run again.
SCALE ?= paper
JOBS  ?=
SIM   ?=
REPRO_FIGURES := figure-9 figure-10 figure-11 figures-cart-table figure-13 figure-14

.PHONY: $(REPRO_FIGURES)

# Passed explicitly so values from the environment and from the command line both count.
$(REPRO_FIGURES): $(STAMP)
	SCALE='$(SCALE)' JOBS='$(JOBS)' SIM='$(SIM)' $(PY) -m reproduction $@
