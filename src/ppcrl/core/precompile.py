"""Run by the tile driver on a cold cache: compile some lane loops into Numba's cache.

    python -m ppcrl.core.precompile NODES LANES FAULTS LITERAL SAFETY EXTERNAL NAME ...

It runs while the process that started it compiles the rest, and writes the same cache
entries that process would (same functions, same signatures, same NUMBA_CACHE_DIR), which
it then loads. It reports its progress on stdout, one line per event ("start NAME",
"done NAME"), so that the other process waits for a loop this one is compiling instead of
compiling it too. If this fails, that process compiles them itself.
"""

import sys


def main(argv: list[str]) -> int:
    from ppcrl.core.variants import compile_lanes

    faults, literal, safety, external = (bool(int(a)) for a in argv[2:6])
    key = (int(argv[0]), int(argv[1]), faults, literal, safety, external)
    for name in argv[6:]:
        print("start", name, flush=True)
        compile_lanes(key, (name,))
        print("done", name, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
