#!/usr/bin/env python3
"""Worst-case stack use of the ARM image, from GCC's -fcallgraph-info=su call graphs.

usage: stack_report.py STACK_SIZE_BYTES FILE.ci...

The deepest path from main (through Reset_Handler) plus, for each interrupt priority level
the port uses, the deepest handler and its exception frame (they can nest: SysTick over
the bus UARTs over the host UART). Exits 1 when that exceeds the reserved stack.

Where the graph alone cannot bound the depth the figure rests on a stated assumption,
printed with it: a recursive call is charged RECURSION_EXTRA more frames of the function
(the core's bus state machine re-enters itself for a bounded number of state steps), and
an indirect call is charged the largest leaf frame in the image (the decoder tables).
"""

from __future__ import annotations

import re
import sys
from functools import lru_cache

# Cortex-M4F exception entry with an FP context: 26 words, plus 4 bytes of alignment.
EXC_FRAME = 26 * 4 + 4
# Priority levels, highest first, with the handlers at each (board_stm32f405.c, clock.c).
ISR_LEVELS = [
    ["SysTick_Handler"],
    ["USART2_IRQHandler", "USART3_IRQHandler", "UART4_IRQHandler", "UART5_IRQHandler", "USART6_IRQHandler"],
    ["USART1_IRQHandler"],
]
# newlib-nano / libgcc routines the image links (Thumb-2 versions use at most this much; they
# carry no .ci, so they are charged this figure and named in the report).
LIBRARY_BOUND = {
    "memcpy": 16, "memset": 16, "memmove": 16, "memcmp": 16, "strlen": 8, "strnlen": 8,
    # libgcc 64-bit division (__udivmoddi4 underneath): 40 B measured with -fstack-usage
    "__aeabi_uldivmod": 64, "__aeabi_ldivmod": 64, "strncpy": 16,
}
RECURSION_EXTRA = 2

NODE = re.compile(r'node: \{ title: "([^"]+)" label: "[^\\"]*\\n[^\\"]*\\n(\d+) bytes \(([^)]*)\)')
EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')


def main(stack_size: int, files: list[str]) -> int:
    frame: dict[str, int] = {}
    kind: dict[str, str] = {}
    calls: dict[str, set[str]] = {}
    for path in files:
        text = open(path, encoding="utf-8").read()
        for name, size, k in NODE.findall(text):
            frame[name] = int(size)
            kind[name] = k
        for src, dst in EDGE.findall(text):
            calls.setdefault(src, set()).add(dst)
    problems: list[str] = []
    library: set[str] = set()

    @lru_cache(maxsize=None)
    def depth(fn: str, path: tuple[str, ...] = ()) -> int:
        if fn in path:
            problems.append("recursion " + " -> ".join(p.split(":")[-1] for p in (*path, fn)))
            return RECURSION_EXTRA * frame.get(fn, 0)
        if fn == "__indirect_call":
            problems.append(f"indirect call in {path[-1].split(':')[-1] if path else '?'}")
            return max((frame[f] for f in frame if not calls.get(f)), default=0)
        if fn not in frame:
            if fn in LIBRARY_BOUND:
                library.add(fn)
                return LIBRARY_BOUND[fn]
            problems.append(f"no stack figure for {fn}")
            return 0
        if kind[fn] not in ("static", "dynamic,bounded"):
            problems.append(f"{fn}: {kind[fn]} stack")
        return frame[fn] + max((depth(c, (*path, fn)) for c in calls.get(fn, ())), default=0)

    main_depth = depth("Reset_Handler")
    total = main_depth
    parts = [f"main path {main_depth} B"]
    for level in ISR_LEVELS:
        present = [h for h in level if h in frame]
        if present:
            worst = max(present, key=depth)
            total += depth(worst) + EXC_FRAME
            parts.append(f"{worst} {depth(worst)} + {EXC_FRAME} B frame")
    print(f"stack: worst case {total} B of {stack_size} B reserved ({'; '.join(parts)})")
    if library:
        print(f"stack: library routines charged a fixed bound: {', '.join(sorted(library))}")
    for p in sorted(set(problems)):
        print(f"stack: assumed for {p} (see stack_report.py)")
    if total > stack_size:
        print("error: worst-case stack exceeds the reserved stack", file=sys.stderr)
    return 0 if total <= stack_size else 1


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1]), sys.argv[2:]))
