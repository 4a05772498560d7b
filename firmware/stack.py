#!/usr/bin/env python3
"""The deepest stack a linked Cortex-M ELF can use from its entry: each
function's frame read off its prologue (push, vpush, sub sp), the calls off
its body (bl, and b/b.w to another function: a tail call, counted as a
call, an upper bound), and the longest path through the call graph.

    python3 stack.py target/thumbv7em-none-eabihf/release/f32 [_start]

Indirect calls (blx rN) are reported, not followed; recursion stops the
count with a message. Needs llvm-objdump.
"""
import re
import subprocess
import sys

elf = sys.argv[1]
entry = sys.argv[2] if len(sys.argv) > 2 else "_start"
text = subprocess.run(
    ["llvm-objdump", "-d", "--no-show-raw-insn", elf], capture_output=True, text=True, check=True
).stdout

funcs = {}  # name -> (frame bytes, set of callees, indirect calls)
name = None
head = re.compile(r"^[0-9a-f]+ <(.+)>:$")
for line in text.splitlines():
    m = head.match(line)
    if m and m.group(1).startswith("$"):
        continue  # an ARM mapping symbol ($t code, $d data): inside a function
    if m:
        name = m.group(1)
        funcs[name] = [0, set(), 0, 0]  # frame, callees, indirect, instructions seen
        continue
    if name is None or "\t" not in line:
        continue
    f = funcs[name]
    ins = line.split("\t", 1)[1].strip()
    op, _, args = ins.partition("\t")
    op = op.strip()
    f[3] += 1
    if f[3] <= 12:  # the prologue
        if op in ("push", "push.w", "stmdb") and "sp" not in args.split("{")[0].replace("sp!", ""):
            f[0] += 4 * len(re.findall(r"\b(r\d+|lr|r1[0-2]|fp|ip)\b", args))
        elif op.startswith("push"):
            f[0] += 4 * len(re.findall(r"\b(r\d+|lr|fp|ip)\b", args))
        elif op.startswith("vpush"):
            regs = re.findall(r"\b([ds])(\d+)\b", args)
            f[0] += sum(8 if k == "d" else 4 for k, _ in regs)
        elif op.startswith("sub") and re.match(r"sp,\s*(sp,\s*)?#", args):
            f[0] += int(re.search(r"#(0x[0-9a-f]+|\d+)", args).group(1), 0)
    if op in ("bl", "b", "b.w", "blx") or op.startswith("b."):
        t = re.search(r"<([^>+]+)>", args)
        if op == "blx" and not t:
            f[2] += 1
        elif t and t.group(1) != name:
            if op in ("bl", "blx") or (op in ("b", "b.w") and "+" not in args.split("<")[1]):
                f[1].add(t.group(1))

memo = {}


def depth(fn, path):
    if fn in path:
        print(f"recursion: {' -> '.join(path + [fn])}")
        return 0, [fn]
    if fn in memo:
        return memo[fn]
    frame, callees, _, _ = funcs.get(fn, [0, set(), 0, 0])
    best, best_path = 0, []
    for c in callees:
        d, p = depth(c, path + [fn])
        if d > best:
            best, best_path = d, p
    memo[fn] = (frame + best, [fn] + best_path)
    return memo[fn]


total, path = depth(entry, [])
indirect = sum(funcs[f][2] for f in funcs)
print(f"{elf}: deepest stack from {entry}: {total} bytes")
for fn in path:
    print(f"  {funcs[fn][0]:6d}  {fn[:100]}")
if indirect:
    print(f"  ({indirect} indirect calls not followed)")
