"""Object-code checks shared by the C tests: the disassembly of an object file, and the conditional
branches and calls of a function in it."""

from __future__ import annotations

import re
import subprocess


def disassembly(obj, objdump: str = "objdump") -> dict[str, list[str]]:
    """Instructions of every function of an object file."""
    out = subprocess.run([objdump, "-dr", "--no-show-raw-insn", str(obj)], capture_output=True, text=True,
                         check=True).stdout
    funcs: dict[str, list[str]] = {}
    cur = None
    for line in out.splitlines():
        m = re.match(r"^[0-9a-f]+ <(.+)>:$", line)
        if m:
            cur = funcs.setdefault(m.group(1), [])
            continue
        reloc = re.match(r"^\s+[0-9a-f]+:\s+R_\w+\s+(\S+)", line)
        if cur is not None and reloc and cur and cur[-1].split()[0] in ("call", "bl", "blx"):
            cur[-1] = f"{cur[-1].split()[0]} <{reloc.group(1).split('-')[0].split('+')[0]}>"  # the real target
            continue
        if cur is not None and re.match(r"^\s+[0-9a-f]+:\s", line) and not reloc:
            ins = line.split(":", 1)[1].strip()
            if ins and not ins.startswith("."):
                cur.append(ins)
    return funcs


def branches_and_calls(funcs: dict[str, list[str]], symbol: str) -> tuple[list[str], set[str], int]:
    """Conditional branches in ``symbol`` and in the functions of the object it calls; the external symbols
    it calls; the number of instructions."""
    bad, external, seen, todo, n = [], set(), set(), [symbol], 0
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        for ins in funcs[f]:
            n += 1
            op = ins.split()[0]
            if re.match(r"j(?!mp\b)[a-z]+$|loop", op) or re.match(
                    r"(b(eq|ne|cs|cc|hs|lo|mi|pl|vs|vc|hi|ls|ge|lt|gt|le)(\.[nw])?|cbn?z)$", op):
                bad.append(f"{f}: {ins}")
            if op in ("call", "bl", "blx"):
                target = re.search(r"<([^>+]+)", ins)
                name = target.group(1) if target else ins
                (todo.append(name) if name in funcs and name != f else external.add(name))
    return bad, external, n
