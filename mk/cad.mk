# Hardware: parametric CAD, BOM, assembly guide (cad/). `make cad ROBOT=panda` writes build/cad/panda/.
ROBOT ?= rizon4
SCALE ?= 0.8
CAD_ROBOTS := rizon4 panda ur5 iiwa

.PHONY: cad cad-all cad-guide

cad: setup
	$(VENV)/bin/airexo-host cad --robot $(ROBOT) --scale $(SCALE) --out $(BUILD)/cad/$(ROBOT)

cad-all: setup
	for r in $(CAD_ROBOTS); do $(VENV)/bin/airexo-host cad --robot $$r --scale $(SCALE) --out $(BUILD)/cad/$$r || exit 1; done

# Re-render the assembly guide's pictures (cad/guide/*.png) and refresh the committed bom.csv (Rizon 4).
cad-guide: setup
	$(VENV)/bin/airexo-host cad --robot rizon4 --no-step --guide --out $(BUILD)/cad/rizon4
	cp $(BUILD)/cad/rizon4/bom.csv bom.csv

