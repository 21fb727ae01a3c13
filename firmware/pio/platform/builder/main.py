"""SCons builder of the offline AirExo STM32 platform (PlatformIO runs it with its SCons).

Same compiler flags as firmware/Makefile: C11, -Wall -Wextra -Werror, Cortex-M4F hard
float, the port's linker script, newlib-nano without syscalls; BIN and HEX next to the ELF
and a size report.
"""

from os.path import join

from SCons.Script import AlwaysBuild, Builder, Default, DefaultEnvironment

env = DefaultEnvironment()
board = env.BoardConfig()
arch = ["-mcpu=%s" % board.get("build.cpu"), "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"]

env.Replace(
    AR="arm-none-eabi-ar",
    AS="arm-none-eabi-as",
    CC="arm-none-eabi-gcc",
    CXX="arm-none-eabi-g++",
    LINK="arm-none-eabi-gcc",
    OBJCOPY="arm-none-eabi-objcopy",
    RANLIB="arm-none-eabi-ranlib",
    SIZETOOL="arm-none-eabi-size",
    PROGSUFFIX=".elf",
    SIZEPROGREGEXP=r"^(?:\.isr_vector|\.text|\.data|\.ARM\.exidx)\s+(\d+).*",
    SIZEDATAREGEXP=r"^(?:\.data|\.bss|\.stack)\s+(\d+).*",
    SIZECHECKCMD="$SIZETOOL -A -d $SOURCES",
    SIZEPRINTCMD="$SIZETOOL -B -d $SOURCES",
)
env.Append(
    CCFLAGS=[*arch, "-Os", "-g", "-ffunction-sections", "-fdata-sections", "-fno-common"],
    CFLAGS=["-std=c11"],
    LINKFLAGS=[*arch, "-nostartfiles", "--specs=nano.specs", "-Wl,--gc-sections", "-Wl,--no-warn-rwx-segments"],
    LIBS=["c", "gcc"],
    BUILDERS=dict(
        ElfToBin=Builder(action="$OBJCOPY -O binary $SOURCES $TARGET", suffix=".bin"),
        ElfToHex=Builder(action="$OBJCOPY -O ihex $SOURCES $TARGET", suffix=".hex"),
    ),
)
if not board.get("build.ldscript", ""):
    env.Replace(LDSCRIPT_PATH=join("$PROJECT_DIR", "ports", "stm32f405", "stm32f405.ld"))

elf = env.BuildProgram()
image = [env.ElfToBin(join("$BUILD_DIR", "${PROGNAME}"), elf), env.ElfToHex(join("$BUILD_DIR", "${PROGNAME}"), elf)]
size = env.Alias("size", elf, env.VerboseAction("$SIZEPRINTCMD", "Calculating size $SOURCE"))
AlwaysBuild(size)
Default([image, size])
