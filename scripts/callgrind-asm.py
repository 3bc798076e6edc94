#!/usr/bin/env python3
"""Instructions executed at each instruction of one function, from a
callgrind profile taken with --dump-instr=yes, beside its disassembly:

    valgrind --tool=callgrind --dump-instr=yes --callgrind-out-file=OUT BINARY ...
    python3 scripts/callgrind-asm.py OUT BINARY 'REGEX'

REGEX picks the function(s) by their callgrind name (e.g.
'World::intersect_avx2'). Prints `count address instruction` for the
address range the counts cover (objdump -d), and the total on stderr.
Where the profile says which instructions of a hot function run how often,
this shows what a source line costs once inlining has spread it out.
"""
import collections
import re
import subprocess
import sys


def counts_of(profile, pattern):
    counts = collections.Counter()
    names = {}
    address = 0
    inside = False
    after_call = False
    position = re.compile(r"(0x[0-9a-f]+|[+-]\d+|\*)")
    with open(profile) as f:
        for line in f:
            if line.startswith(("fn=", "cfn=")):
                m = re.match(r"c?fn=\((\d+)\)(?: (.*))?", line.strip())
                if m and m.group(2):
                    names[m.group(1)] = m.group(2)
                if m and line.startswith("fn="):
                    inside = re.search(pattern, names.get(m.group(1), "")) is not None
                continue
            if line.startswith("calls="):
                # The next line is the call's cost: inclusive, not this
                # instruction's own count; it only moves the address.
                after_call = True
                continue
            if line.startswith(("cfi=", "cfl=", "fl=", "fi=", "fe=", "ob=", "cob=")):
                continue
            m = position.match(line)
            if not m:
                continue
            a = m.group(1)
            if a.startswith("0x"):
                address = int(a, 16)
            elif a != "*":
                address += int(a)
            if after_call:
                after_call = False
                continue
            fields = line.split()
            if inside and len(fields) >= 3 and fields[-1].isdigit():
                counts[address] += int(fields[-1])
    return counts


def main():
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    profile, binary, pattern = sys.argv[1:]
    counts = counts_of(profile, pattern)
    if not counts:
        sys.exit(f"no instructions of a function matching {pattern!r} in {profile}")
    print(sum(counts.values()), file=sys.stderr)
    lo, hi = min(counts), max(counts)
    listing = subprocess.run(
        ["objdump", "-d", "--no-show-raw-insn", f"--start-address={lo}", f"--stop-address={hi + 16}", binary],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    for line in listing.splitlines():
        m = re.match(r"\s*([0-9a-f]+):\s*(.*)", line)
        if m:
            a = int(m.group(1), 16)
            print(f"{counts.get(a, 0):>10} {a:x} {m.group(2)}")


if __name__ == "__main__":
    main()
