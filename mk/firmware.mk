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
