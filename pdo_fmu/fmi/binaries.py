"""What a native FMU binary needs and exports, read from the file itself; universal dylibs.

Small readers of the three formats (no binutils or LLVM needed, so the checks run wherever
the build runs): :func:`read_elf` (machine, DT_NEEDED libraries, the versions it needs such
as ``GLIBC_2.17``, exported symbols), :func:`read_pe` (machine, imported DLLs and functions,
exports), :func:`read_macho` (one entry per slice of a thin or universal file: CPU, minimum
macOS, linked dylibs, exports from the export trie), :func:`fmi_functions` (what an FMU must
export); :func:`pdo_fmu.fmi.platforms.binary_problems` checks a binary with them.
:func:`write_universal` joins thin Mach-O files into one universal ("fat") file, as
``lipo -create`` does.
"""

from __future__ import annotations

import re
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = ["ElfInfo", "PeInfo", "MachOSlice", "read_elf", "read_pe", "read_macho",
           "write_universal", "fmi_functions", "ALLOWED_DLLS", "ALLOWED_SO", "CPU_TYPES",
           "FormatError"]

#: Mach-O CPU types (mach/machine.h) by FMI architecture name.
CPU_TYPES = {"x86_64": 0x01000007, "aarch64": 0x0100000C}
_CPU_NAMES = {v: k for k, v in CPU_TYPES.items()}
_ELF_MACHINES = {62: "x86_64", 183: "aarch64"}
_PE_MACHINES = {0x8664: "x86_64", 0xAA64: "aarch64"}
#: DLLs a Windows binary may import: KERNEL32 and the C runtime of every Windows 10 or later
#: (the UCRT's api-ms-win-crt-* sets, ucrtbase, msvcrt).
ALLOWED_DLLS = re.compile(r"(kernel32|msvcrt|ucrtbase|api-ms-win-crt-[a-z0-9-]+)\.dll", re.I)
#: Libraries a Linux binary may need: glibc's own.
ALLOWED_SO = re.compile(r"(libc\.so\.6|libm\.so\.6|libdl\.so\.2|libpthread\.so\.0|"
                        r"ld-linux-(x86-64|aarch64)\.so\.[12])")


class FormatError(ValueError):
    """A file that is not a binary of the expected format."""


@dataclass(frozen=True)
class ElfInfo:
    """An ELF shared library (64-bit little endian)."""

    machine: str                 #: x86_64 or aarch64
    needed: tuple[str, ...]      #: DT_NEEDED, in order
    versions: frozenset[str]     #: version names needed (.gnu.version_r), e.g. GLIBC_2.14
    exports: frozenset[str]      #: defined global/weak symbols of default visibility

    def glibc_max(self) -> tuple[int, ...]:
        """The highest GLIBC_x.y[.z] needed, (0,) if none."""
        found = [tuple(int(p) for p in v[6:].split(".")) for v in self.versions
                 if re.fullmatch(r"GLIBC_\d+(\.\d+)*", v)]
        return max(found, default=(0,))


@dataclass(frozen=True)
class PeInfo:
    """A PE32+ DLL."""

    machine: str
    imports: dict[str, tuple[str, ...]]  #: DLL name → imported functions (ordinals as #n)
    exports: frozenset[str]


@dataclass(frozen=True)
class MachOSlice:
    """One architecture of a Mach-O file."""

    arch: str                    #: x86_64 or aarch64
    cputype: int
    cpusubtype: int
    offset: int                  #: of the slice in the file (0 for a thin file)
    size: int
    align: int                   #: log2 of the slice's alignment in a universal file
    minos: str                   #: minimum macOS (LC_BUILD_VERSION or LC_VERSION_MIN_MACOSX)
    dylibs: tuple[str, ...]      #: LC_LOAD_DYLIB and the like
    exports: frozenset[str]      #: symbols of the export trie, without the leading underscore
    signed: bool                 #: has LC_CODE_SIGNATURE (arm64 code must be signed)


def _cstr(data: bytes, offset: int) -> str:
    end = data.index(b"\0", offset)
    return data[offset:end].decode("utf-8", "replace")


# ------------------------------------------------------------------------------------ ELF
def read_elf(path: str | Path) -> ElfInfo:
    """Read an ELF64 little-endian shared library.

    Raises
    ------
    FormatError
        For anything else.
    """
    data = Path(path).read_bytes()
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        raise FormatError(f"{path} is not a 64-bit little-endian ELF file")
    machine = struct.unpack_from("<H", data, 18)[0]
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize)
                for i in range(shnum)]

    def strtab(index: int) -> int:
        return sections[index][4]  # sh_offset

    needed: list[str] = []
    versions: set[str] = set()
    exports: set[str] = set()
    for _name, kind, _flags, _addr, off, size, link, _info, _align, entsize in sections:
        if kind == 6:  # SHT_DYNAMIC
            for k in range(0, size, 16):
                tag, val = struct.unpack_from("<qQ", data, off + k)
                if tag == 0:
                    break
                if tag == 1:  # DT_NEEDED
                    needed.append(_cstr(data, strtab(link) + val))
        elif kind == 0x6FFFFFFE:  # SHT_GNU_verneed
            pos = off
            while True:
                _ver, cnt, _file, aux, nxt = struct.unpack_from("<HHIII", data, pos)
                apos = pos + aux
                for _ in range(cnt):
                    _hash, _fl, _other, name, anext = struct.unpack_from("<IHHII", data, apos)
                    versions.add(_cstr(data, strtab(link) + name))
                    apos += anext
                if not nxt:
                    break
                pos += nxt
        elif kind == 11:  # SHT_DYNSYM
            for k in range(entsize, size, entsize or 24):  # entry 0 is the null symbol
                name, info, other, shndx, _value, _size = struct.unpack_from("<IBBHQQ", data,
                                                                              off + k)
                if shndx != 0 and info >> 4 in (1, 2) and other & 3 == 0:
                    exports.add(_cstr(data, strtab(link) + name))
    return ElfInfo(_ELF_MACHINES.get(machine, f"machine {machine}"), tuple(needed),
                   frozenset(versions), frozenset(exports))


# ------------------------------------------------------------------------------------- PE
def read_pe(path: str | Path) -> PeInfo:
    """Read a PE32+ DLL: its imports (also delay-load ones) and exports.

    Raises
    ------
    FormatError
        For anything else.
    """
    data = Path(path).read_bytes()
    if data[:2] != b"MZ":
        raise FormatError(f"{path} is not a PE file (no MZ header)")
    pe, = struct.unpack_from("<I", data, 0x3C)
    if data[pe:pe + 4] != b"PE\0\0":
        raise FormatError(f"{path} is not a PE file (no PE signature)")
    machine, nsections = struct.unpack_from("<HH", data, pe + 4)
    opt_size, = struct.unpack_from("<H", data, pe + 20)
    opt = pe + 24
    if struct.unpack_from("<H", data, opt)[0] != 0x20B:
        raise FormatError(f"{path} is not PE32+ (64-bit)")
    ndirs, = struct.unpack_from("<I", data, opt + 108)
    dirs = [struct.unpack_from("<II", data, opt + 112 + 8 * i) for i in range(ndirs)]
    sections = [struct.unpack_from("<8sIIII", data, opt + opt_size + 40 * i)
                for i in range(nsections)]

    def at(rva: int) -> int:
        for _name, vsize, vaddr, rawsize, rawptr in sections:
            if vaddr <= rva < vaddr + max(vsize, rawsize):
                return rawptr + rva - vaddr
        raise FormatError(f"{path}: RVA {rva:#x} is in no section")

    imports: dict[str, tuple[str, ...]] = {}

    def thunks(rva: int) -> tuple[str, ...]:
        names, pos = [], at(rva)
        while True:
            entry, = struct.unpack_from("<Q", data, pos)
            if entry == 0:
                return tuple(names)
            names.append(f"#{entry & 0xFFFF}" if entry >> 63 else _cstr(data, at(entry) + 2))
            pos += 8

    if ndirs > 1 and dirs[1][0]:  # the import directory
        pos = at(dirs[1][0])
        while True:
            lookup, _stamp, _fwd, name, first = struct.unpack_from("<IIIII", data, pos)
            if not (lookup or name or first):
                break
            imports[_cstr(data, at(name))] = thunks(lookup or first)
            pos += 20
    if ndirs > 13 and dirs[13][0]:  # delay-load imports
        pos = at(dirs[13][0])
        while True:
            _attr, name, _hmod, _iat, names, *_ = struct.unpack_from("<IIIIIIII", data, pos)
            if not name:
                break
            imports[_cstr(data, at(name))] = thunks(names)
            pos += 32
    exports: set[str] = set()
    if dirs and dirs[0][0]:
        pos = at(dirs[0][0])
        n_names, = struct.unpack_from("<I", data, pos + 24)
        names_rva, = struct.unpack_from("<I", data, pos + 32)
        for i in range(n_names):
            exports.add(_cstr(data, at(struct.unpack_from("<I", data, at(names_rva) + 4 * i)[0])))
    return PeInfo(_PE_MACHINES.get(machine, f"machine {machine:#x}"), imports,
                  frozenset(exports))


# --------------------------------------------------------------------------------- Mach-O
_FAT_MAGIC = 0xCAFEBABE
_MH_MAGIC_64 = 0xFEEDFACF


def _uleb(data: bytes, pos: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        byte = data[pos]
        pos += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if byte < 0x80:
            return value, pos


def _trie(data: bytes, start: int, size: int) -> set[str]:
    """The names of the export trie at ``start`` (dyld's format: terminal size, its info,
    then the edges: a string and the child's offset)."""
    names: set[str] = set()
    todo = [(0, "")]
    seen: set[int] = set()
    while todo:
        node, prefix = todo.pop()
        if node in seen or node >= size:
            continue
        seen.add(node)
        pos = start + node
        terminal, pos = _uleb(data, pos)
        if terminal:
            names.add(prefix)
        pos += terminal
        count = data[pos]
        pos += 1
        for _ in range(count):
            end = data.index(b"\0", pos)
            edge = data[pos:end].decode("utf-8", "replace")
            child, pos = _uleb(data, end + 1)
            todo.append((child, prefix + edge))
    return names


def _version(v: int) -> str:
    return f"{v >> 16}.{(v >> 8) & 0xFF}" + (f".{v & 0xFF}" if v & 0xFF else "")


def _thin(data: bytes, offset: int, size: int, align: int, path: str | Path) -> MachOSlice:
    magic, cputype, cpusubtype, _ftype, ncmds, _sizeofcmds, _flags, _res = struct.unpack_from(
        "<IiiIIIII", data, offset)
    if magic != _MH_MAGIC_64:
        raise FormatError(f"{path}: no 64-bit Mach-O header at offset {offset}")
    pos = offset + 32
    minos, dylibs, exports, symtab, signed = "", [], set(), None, False
    trie: tuple[int, int] | None = None
    for _ in range(ncmds):
        cmd, cmdsize = struct.unpack_from("<II", data, pos)
        cmd &= 0x7FFFFFFF  # LC_REQ_DYLD
        if cmd == 0x32:  # LC_BUILD_VERSION
            minos = _version(struct.unpack_from("<I", data, pos + 12)[0])
        elif cmd == 0x24 and not minos:  # LC_VERSION_MIN_MACOSX
            minos = _version(struct.unpack_from("<I", data, pos + 8)[0])
        elif cmd in (0xC, 0x18, 0x1F, 0x23):  # LC_LOAD_DYLIB, _WEAK_, REEXPORT_, LAZY_LOAD_
            dylibs.append(_cstr(data, pos + struct.unpack_from("<I", data, pos + 8)[0]))
        elif cmd == 0x22:  # LC_DYLD_INFO(_ONLY): export_off, export_size at +40
            off, n = struct.unpack_from("<II", data, pos + 40)
            if n:
                trie = (off, n)
        elif cmd == 0x33:  # LC_DYLD_EXPORTS_TRIE
            off, n = struct.unpack_from("<II", data, pos + 8)
            trie = (off, n)
        elif cmd == 0x2:  # LC_SYMTAB
            symtab = struct.unpack_from("<IIII", data, pos + 8)
        elif cmd == 0x1D:  # LC_CODE_SIGNATURE
            signed = True
        pos += cmdsize
    if trie is not None:
        exports = _trie(data, offset + trie[0], trie[1])
    elif symtab is not None:  # no trie: the external symbols defined in a section
        symoff, nsyms, stroff, _strsize = symtab
        for k in range(nsyms):
            strx, ntype, _sect, _desc, _value = struct.unpack_from("<IBBHQ", data,
                                                                   offset + symoff + 16 * k)
            if ntype & 0xE0 == 0 and ntype & 0x01 and ntype & 0x0E == 0x0E and not ntype & 0x10:
                exports.add(_cstr(data, offset + stroff + strx))
    return MachOSlice(_CPU_NAMES.get(cputype, f"cputype {cputype:#x}"), cputype, cpusubtype,
                      offset, size, align, minos, tuple(dylibs),
                      frozenset(e[1:] if e.startswith("_") else e for e in exports), signed)


def read_macho(path: str | Path) -> list[MachOSlice]:
    """The slices of a thin (one) or universal (each architecture) 64-bit Mach-O file.

    Raises
    ------
    FormatError
        For anything else.
    """
    data = Path(path).read_bytes()
    if len(data) < 32:
        raise FormatError(f"{path} is not a Mach-O file")
    if struct.unpack_from(">I", data, 0)[0] == _FAT_MAGIC:
        n, = struct.unpack_from(">I", data, 4)
        if not 0 < n < 16:
            raise FormatError(f"{path}: {n} architectures in its universal header")
        slices = []
        for k in range(n):
            _cpu, _sub, off, size, align = struct.unpack_from(">iiIII", data, 8 + 20 * k)
            if off % (1 << align) or off + size > len(data):
                raise FormatError(f"{path}: slice {k} at {off} (+{size}) is misplaced")
            slices.append(_thin(data, off, size, align, path))
        return slices
    if struct.unpack_from("<I", data, 0)[0] != _MH_MAGIC_64:
        raise FormatError(f"{path} is not a 64-bit Mach-O file")
    return [_thin(data, 0, len(data), 0, path)]


def write_universal(slices: Sequence[str | Path], out: str | Path) -> Path:
    """Write the universal (fat) Mach-O file ``out`` of thin 64-bit ``slices``: the big-endian
    header {0xCAFEBABE, count} and one {cputype, cpusubtype, offset, size, align} per slice,
    then the slices, each at a multiple of its alignment (2^14 for arm64, the page size of
    Apple silicon, 2^12 for x86-64, as lipo places them), in the order given.

    Raises
    ------
    FormatError
        For a slice that is not a thin 64-bit Mach-O file, or two of one architecture.
    """
    blobs = [Path(s).read_bytes() for s in slices]
    heads = []
    for blob, path in zip(blobs, slices, strict=True):
        if len(blob) < 32 or struct.unpack_from("<I", blob, 0)[0] != _MH_MAGIC_64:
            raise FormatError(f"{path} is not a thin 64-bit Mach-O file")
        heads.append(struct.unpack_from("<ii", blob, 4))  # cputype, cpusubtype
    if len({cpu for cpu, _ in heads}) != len(heads):
        raise FormatError(f"slices = {[str(s) for s in slices]!r}: two of one architecture")
    body = bytearray(struct.pack(">II", _FAT_MAGIC, len(blobs)))
    offset = 8 + 20 * len(blobs)
    places = []
    for blob, (cpu, sub) in zip(blobs, heads, strict=True):
        align = 14 if cpu == CPU_TYPES["aarch64"] else 12
        offset = -(-offset // (1 << align)) * (1 << align)  # up to a multiple of 2^align
        places.append((cpu, sub, offset, len(blob), align))
        offset += len(blob)
    for place in places:
        body += struct.pack(">iiIII", *place)
    for blob, (_cpu, _sub, off, _size, _align) in zip(blobs, places, strict=True):
        body += b"\0" * (off - len(body)) + blob
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(bytes(body))
    return out


# ----------------------------------------------------------------------------- the checks
def fmi_functions(fmi: int) -> frozenset[str]:
    """The functions a native co-simulation FMU of FMI ``fmi`` (2 or 3) exports, from the
    vendored headers: FMI 2.0 the common and the co-simulation ones (a co-simulation FMU has
    no Model Exchange functions), FMI 3.0 every one (the others answer fmi3Error, design §6).
    """
    from importlib.resources import files

    text = (files("pdo_fmu.fmi") / "native" / "include" / f"fmi{fmi}Functions.h").read_text()
    names = set(re.findall(rf"FMI{fmi}_Export\s+fmi{fmi}\w+TYPE\s+(fmi{fmi}\w+);", text))
    if fmi == 2:
        start = text.index("Functions for FMI2 for Model Exchange")
        end = text.index("Functions for FMI2 for Co-Simulation", start)
        names -= set(re.findall(r"#define\s+(fmi2\w+)", text[start:end]))
    return frozenset(names)
