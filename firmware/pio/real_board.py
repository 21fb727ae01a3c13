"""Extra script for the ststm32 environments: our own startup code and no syscalls."""

Import("env")  # noqa: F821  (SCons injects Import)

env.Append(LINKFLAGS=["-nostartfiles", "--specs=nano.specs", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"])  # noqa: F821
