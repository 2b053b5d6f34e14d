"""What the linker put in a firmware for the law: the GNU ld map file read, and a symbol's address.

The embedded benchmark (:mod:`lmict.codegen.embedded`) links each law with newlib for a Cortex-M target
and ``-Wl,--gc-sections``; the map file (``-Wl,-Map``) says which archive members were pulled in and why
("Archive member included to satisfy reference by file (symbol)") and the size of every kept input
section.  From it :func:`map_sizes` attributes the bytes of code and constant data to the law itself, to
the libm / libgcc / libc members the law needs (soft-float, sin/cos, ...) and to the rest (the harness and
its start-up code).  :func:`symbol_address` reads the addresses the instruction counter brackets.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

from ..symbolic.errors import CodegenError


def law_members(map_text: str, law_objects: tuple[str, ...]) -> set[str]:
    """Archive members the linker pulled in for the law (directly or through other such members), from the
    map's "Archive member included to satisfy reference by file (symbol)" section.

    Parameters
    ----------
    map_text : str
        The linker map's text.
    law_objects : tuple of str
        The object files of the law (``cartpole.o``), matched against the end of each origin's path.

    Returns
    -------
    set of str
        The members as ``lib<x>.a(<object>)``, closed under "pulled in by": a member needed by a member the
        law needs is the law's too.
    """
    head = map_text.split("Discarded input sections", 1)[0]
    pairs = [(_member_key(m), _member_key(by) or by)
             for m, by in re.findall(r"^(\S+\.a\([^)]+\))\s+(\S+) \(", head, re.M)]
    law: set[str] = set()
    changed = True
    while changed:
        changed = False
        for member, by in pairs:
            if member not in law and (any(by.endswith("/" + o) or by == o for o in law_objects) or by in law):
                law.add(member)
                changed = True
    return law


def _member_key(path: str) -> str | None:
    """``libm.a(lib_a-sf_sin.o)`` of an archive member's path (None for a plain object)."""
    m = re.search(r"(lib[\w+-]+\.a\([^)]+\))", path)
    return m.group(1) if m else None


def map_sizes(map_text: str, law_objects: tuple[str, ...]) -> dict:
    """Bytes of the kept input sections of the linker map, by origin: the law, the libm / libgcc / libc
    members pulled in for the law, and the rest (harness, start-up and what they pull in).

    Only ``.text``, ``.rodata`` and ``.data`` sections count (not ``.bss``: it takes no flash).

    Parameters
    ----------
    map_text : str
        The linker map's text.
    law_objects : tuple of str
        The object files of the law (``cartpole.o``), matched against the end of each origin's path.

    Returns
    -------
    dict
        Bytes by origin: ``law``, ``libm``, ``libgcc``, ``libc``, ``harness``, and ``members``:
        ``"<lib>:<object>"`` -> bytes of each library member counted for the law, sorted by name.
    """
    pulled = law_members(map_text, law_objects)
    body = map_text.split("Linker script and memory map", 1)[-1]
    sizes = {"law": 0, "libm": 0, "libgcc": 0, "libc": 0, "harness": 0}
    members: dict[str, int] = {}
    pending = None
    for line in body.splitlines():
        m = re.match(r"^ (\.[\w.$-]+)\s*$", line)
        if m:
            pending = m.group(1)
            continue
        m = re.match(r"^ (\.[\w.$-]+)\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S.*)$", line)
        m2 = None if m else re.match(r"^\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S.*)$", line) if pending else None
        if m:
            sec, size, origin = m.group(1), int(m.group(3), 16), m.group(4)
        elif m2:
            sec, size, origin = pending, int(m2.group(2), 16), m2.group(3)
        else:
            pending = None
            continue
        pending = None
        if not sec.startswith((".text", ".rodata", ".data")) or size == 0:
            continue
        origin = origin.strip()
        if any(origin.endswith(o) for o in law_objects):
            sizes["law"] += size
            continue
        arch = re.search(r"lib(m|gcc|c|c_nano|m_nano)\.a\(([^)]+)\)", origin)
        if arch and _member_key(origin) in pulled:
            lib = {"m": "libm", "m_nano": "libm", "gcc": "libgcc", "c": "libc", "c_nano": "libc"}[arch.group(1)]
            sizes[lib] += size
            key = f"{lib}:{arch.group(2)}"
            members[key] = members.get(key, 0) + size
        else:
            sizes["harness"] += size
    sizes["members"] = dict(sorted(members.items()))
    return sizes


def symbol_address(elf: Path, name: str) -> int:
    """The address of a symbol of the firmware (``arm-none-eabi-nm``), without the Thumb bit.

    Parameters
    ----------
    elf : Path
        The linked firmware.
    name : str
        The symbol (``lmict_call_site``, ``lmict_call_return``: the labels around the law's call).

    Returns
    -------
    int
        Its address, bit 0 cleared (a Thumb function's symbol has it set).

    Raises
    ------
    CodegenError
        When the symbol is not in the firmware's symbol table.
    """
    proc = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=False)
    for line in proc.stdout.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[2] == name:
            return int(parts[0], 16) & ~1
    raise CodegenError(f"symbol {name} not found in {elf}")
