# Firmware area (issue 4): the STM32F405 ARM image, the offline PlatformIO build and the
# QEMU firmware-in-the-loop bridge. Included by the top Makefile; VENV, PY, BUILD exist.

.PHONY: firmware-arm firmware-arm-feather firmware-pio firmware-flash

# ELF/BIN/HEX in build/stm32f405-generic/ with the size and stack report.
firmware-arm:
	$(MAKE) -C firmware BOARD=generic BUILD_DIR=$(abspath $(BUILD))/stm32f405-generic

firmware-arm-feather:
	$(MAKE) -C firmware BOARD=feather BUILD_DIR=$(abspath $(BUILD))/stm32f405-feather

firmware-flash: firmware-arm
	$(MAKE) -C firmware BOARD=generic BUILD_DIR=$(abspath $(BUILD))/stm32f405-generic flash

TEST_PREREQS += firmware-arm

# The QEMU bridge on its own (hil_sim/qemu/CMakeLists.txt then builds the core and the sim
# world it needs). `make native` also builds it (build/hil_sim/qemu/), which the test uses.
.PHONY: qemu-bridge
qemu-bridge:
	cmake -S hil_sim/qemu -B $(BUILD)/qemu-bridge -G Ninja >/dev/null
	cmake --build $(BUILD)/qemu-bridge

# Offline PlatformIO build (env "offline"): PLATFORMIO_CORE_DIR inside build/, tool-scons
# made from pip's SCons by firmware/pio/setup_core.py, the local platform and the
# toolchain link package under firmware/pio/. No download, no telemetry.
PIO_CORE := $(abspath $(BUILD))/pio-core
PIO_ENV := PLATFORMIO_CORE_DIR=$(PIO_CORE) PLATFORMIO_SETTING_ENABLE_TELEMETRY=No \
  PLATFORMIO_SETTING_CHECK_PLATFORMIO_INTERVAL=3650 PLATFORMIO_SETTING_CHECK_PRUNE_SYSTEM_THRESHOLD=0
.PHONY: firmware-pio
firmware-pio:
	$(PY) firmware/pio/setup_core.py $(PIO_CORE)
	cd firmware && $(PIO_ENV) $(abspath $(VENV))/bin/pio run -e offline -e offline_feather

TEST_PREREQS += firmware-pio
