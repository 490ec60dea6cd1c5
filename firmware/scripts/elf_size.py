"""Print the flash and RAM an ELF32 firmware image uses, from its section headers.

Flash holds every allocated section with contents (vector table, code, read-only data and the
initial values of .data); RAM holds every allocated writable section (.data, .bss, .uninit).
Usage: python3 elf_size.py FIRMWARE.elf [--flash-kib 1024] [--ram-kib 320]
"""

from __future__ import annotations

import argparse
import struct
import sys
from pathlib import Path

SHF_WRITE = 0x1
SHF_ALLOC = 0x2
SHT_NOBITS = 8


def sections(data: bytes) -> list[tuple[str, int, int, int]]:
    """(name, type, flags, size) of every section of a little-endian ELF32 file."""
    if data[:4] != b"\x7fELF" or data[4] != 1 or data[5] != 1:
        raise ValueError("not a little-endian 32-bit ELF file")
    (shoff,) = struct.unpack_from("<I", data, 0x20)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x2E)
    headers = [struct.unpack_from("<IIIIIIIIII", data, shoff + i * shentsize) for i in range(shnum)]
    names_offset = headers[shstrndx][4]
    out = []
    for name, kind, flags, _addr, _offset, size, *_ in headers:
        start = names_offset + name
        label = data[start : data.index(b"\0", start)].decode()
        out.append((label, kind, flags, size))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("elf", type=Path)
    parser.add_argument("--flash-kib", type=int, default=1024)
    parser.add_argument("--ram-kib", type=int, default=320)
    args = parser.parse_args()
    try:
        table = sections(args.elf.read_bytes())
    except (OSError, ValueError, struct.error) as error:
        print(f"{args.elf}: {error}", file=sys.stderr)
        return 1
    flash = ram = 0
    for name, kind, flags, size in table:
        if not flags & SHF_ALLOC or size == 0:
            continue
        in_flash = kind != SHT_NOBITS
        in_ram = bool(flags & SHF_WRITE)
        flash += size if in_flash else 0
        ram += size if in_ram else 0
        where = " + ".join(w for w, on in (("flash", in_flash), ("RAM", in_ram)) if on)
        print(f"  {name:<16} {size:>8} B  {where}")
    for label, used, kib in (("flash", flash, args.flash_kib), ("RAM", ram, args.ram_kib)):
        print(f"{label + ':':<6} {used} B of {kib} KiB ({100 * used / (kib * 1024):.1f}%)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
