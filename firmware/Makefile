# ARM image of the AirExo firmware for the STM32F405 (Debian's gcc-arm-none-eabi + newlib).
#   make -C firmware                 ELF, BIN, HEX, size and worst-case stack report
#   make -C firmware BOARD=feather   the Adafruit Feather STM32F405 pin map
#   make -C firmware flash           write it through the ROM DFU bootloader (dfu-util)
#   make -C firmware flash-stlink    ... or an ST-Link (st-flash); flash-openocd with OpenOCD
# The native build of the core (CMake) lives in firmware/CMakeLists.txt.

BOARD ?= generic
CROSS ?= arm-none-eabi-
CC := $(CROSS)gcc
OBJCOPY := $(CROSS)objcopy
SIZE := $(CROSS)size
PYTHON ?= python3

ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))
PORT := $(ROOT)/ports/stm32f405
BUILD_DIR ?= $(abspath $(ROOT)/../build/stm32f405-$(BOARD))
TARGET := $(BUILD_DIR)/airexo

CORE_SRCS ?= $(wildcard $(ROOT)/src/*.c)
PORT_SRCS := $(wildcard $(PORT)/*.c)
SRCS := $(CORE_SRCS) $(PORT_SRCS)
OBJS := $(patsubst $(ROOT)/%.c,$(BUILD_DIR)/%.o,$(SRCS))

BOARD_DEFS_generic :=
BOARD_DEFS_feather := -DAIREXO_BOARD_FEATHER_F405
ifeq ($(origin BOARD_DEFS_$(BOARD)),undefined)
$(error BOARD must be generic or feather)
endif

# DEVICE_INFO carries build_id char[12]: the short hash, -dirty marked with a '+'.
BUILD_ID := $(shell git -C $(ROOT) describe --always --dirty=+ --abbrev=10 2>/dev/null | cut -c1-11)
BUILD_ID := $(if $(BUILD_ID),$(BUILD_ID),unknown)

STACK_SIZE := 4096
ARCH := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
CFLAGS := -std=c11 -Wall -Wextra -Werror -Os -g3 $(ARCH) -ffunction-sections -fdata-sections \
  -fno-common -fstack-usage -fcallgraph-info=su -I$(ROOT)/src -I$(PORT) \
  -DDEVICE_BUILD_ID='"$(BUILD_ID)"' $(BOARD_DEFS_$(BOARD)) $(EXTRA_CFLAGS)
# newlib-nano for memcpy/memset and friends; no syscalls are linked, so anything that would
# need a heap (malloc, printf) fails the link instead of slipping in.
LDFLAGS := $(ARCH) -nostartfiles --specs=nano.specs -T $(PORT)/stm32f405.ld -Wl,--gc-sections \
  -Wl,-Map=$(TARGET).map -Wl,--no-warn-rwx-segments -Wl,--defsym=STACK_SIZE=$(STACK_SIZE)

.PHONY: all size stack clean flash flash-stlink flash-openocd dfu-check
all: $(TARGET).elf $(TARGET).bin $(TARGET).hex size stack

$(BUILD_DIR)/%.o: $(ROOT)/%.c $(MAKEFILE_LIST)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -MMD -MP -c $< -o $@

$(TARGET).elf: $(OBJS) $(PORT)/stm32f405.ld
	$(CC) $(LDFLAGS) $(OBJS) -lc -lgcc -o $@

$(TARGET).bin: $(TARGET).elf
	$(OBJCOPY) -O binary $< $@

$(TARGET).hex: $(TARGET).elf
	$(OBJCOPY) -O ihex $< $@

size: $(TARGET).elf $(TARGET).bin
	@$(SIZE) $<
	@$(PYTHON) $(PORT)/size_report.py $(SIZE) $(TARGET).elf $(TARGET).bin

stack: $(TARGET).elf
	@$(PYTHON) $(PORT)/stack_report.py $(STACK_SIZE) $(OBJS:.o=.ci)

# ---- flashing ----
# DFU: hold BOOT0 high (Feather: jumper B0 to 3V3), reset, plug USB; `dfu-util -l` then
# lists "@Internal Flash /0x08000000". :leave starts the firmware when the write is done.
flash: $(TARGET).bin
	dfu-util -a 0 -d 0483:df11 -s 0x08000000:leave -D $<

dfu-check:
	dfu-util -l

flash-stlink: $(TARGET).bin
	st-flash --reset write $< 0x08000000

flash-openocd: $(TARGET).elf
	openocd -f interface/stlink.cfg -f target/stm32f4x.cfg -c "program $< verify reset exit"

clean:
	rm -rf $(BUILD_DIR)

-include $(OBJS:.o=.d)
