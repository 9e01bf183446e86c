//! Reading a plugin's [`PluginDeclaration`](super::PluginDeclaration) out of its ELF file
//! *without loading it*: nothing of the library runs, not even its initialisers, because
//! the file is only read as bytes (issue #20: `cl1 plugins pin` and `cl1 check` show what an
//! untrusted library declares).
//!
//! The declaration is the `#[repr(C)]` static `CL1_PLUGIN_DECLARATION`: a `u32` ABI version
//! at offset 0, then three pointers to NUL-terminated strings (framework version, compiler
//! version, name) at offsets 8, 16 and 24, then the registration function (never read
//! here) at 32 and, since ABI version 2, a pointer to the dependency versions at 40 (read
//! only when the ABI version is this host's: in other ABI versions that word may be
//! anything). The reader
//!
//! 1. finds the symbol in the dynamic symbol table (`SHT_DYNSYM` and its string table);
//! 2. maps its virtual address to a file offset through the `PT_LOAD` program headers;
//! 3. reads the ABI version from the file;
//! 4. resolves each pointer the way the dynamic loader would, from the relocation that
//!    targets it in a `SHT_RELA` table (`*_RELATIVE`: the addend; an absolute 64-bit
//!    relocation: the symbol's value plus the addend), or else from the word in the file
//!    (where packed `SHT_RELR` relocations leave the link-time address);
//! 5. reads each string (at most [`MAX_STRING`] bytes) from the file.
//!
//! Before any of this, the reader checks that everything the headers describe lies within
//! the file ([`check_loadable`], which the loader also runs before the dynamic loader maps
//! the file: a truncated library would otherwise be mapped past its end and fault with
//! SIGBUS, issue #28): the header tables, every `PT_LOAD` segment, every section with
//! contents, the segments the dynamic loader reads and the tables its dynamic section names.
//!
//! Only 64-bit little-endian ELF is read (x86-64, AArch64, RISC-V 64); anything else is an
//! [`ElfError`], never a panic: every offset is bounds-checked, because the file is
//! untrusted input. What the file declares is what it *says*, not a proof of what it does:
//! trust still comes from the pin or the user (see [`super::trust`]).

use super::declaration::DECLARATION_SYMBOL;

/// The longest declaration string read (the real ones are well under 200 bytes).
pub const MAX_STRING: usize = 4096;

/// What a library's declaration says, read from the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StaticDeclaration {
    /// The declared plugin ABI version.
    pub abi_version: u32,
    /// The `cl1` version (with its source fingerprint) it was built against.
    pub framework_version: String,
    /// The compiler that built it.
    pub rustc_version: String,
    /// The plugin's own name.
    pub name: String,
    /// The versions of the crates whose types cross the boundary (`nalgebra 0.35.0`); read
    /// only when `abi_version` is this host's (`None` otherwise).
    pub dependency_versions: Option<String>,
}

/// Why the declaration could not be read from the file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ElfError {
    /// Not an ELF file (a Mach-O or PE library, or not a library at all).
    #[error("not an ELF file")]
    NotElf,
    /// An ELF flavour this reader does not handle.
    #[error("unsupported ELF file: {0}")]
    Unsupported(&'static str),
    /// A header, table or string points outside the file or is malformed.
    #[error("malformed ELF file: {0}")]
    Malformed(&'static str),
    /// A part of the file that its headers describe (a `PT_LOAD` segment, the program or
    /// section header table, a section, a segment the dynamic loader reads) extends past the
    /// end of the file: a truncated copy. The dynamic loader would map it and the process
    /// would fault (SIGBUS) at the first access.
    #[error("truncated: {what} ends at byte {end}, the file has {len} bytes")]
    Truncated {
        /// The part (`PT_LOAD segment 2`, numbered as the program headers are, from 0).
        what: String,
        /// The offset of its end.
        end: u64,
        /// The file's size.
        len: u64,
    },
    /// An address the dynamic loader reads (a segment it reads, or a table the dynamic
    /// section names) lies outside the segments it maps.
    #[error(
        "malformed ELF file: {what} at address {address:#x} ({size} bytes) lies outside the loaded segments"
    )]
    Unmapped {
        /// The segment or dynamic-section entry (`DT_RELA`).
        what: String,
        /// Its virtual address.
        address: u64,
        /// Its size in bytes.
        size: u64,
    },
    /// The file exports no declaration symbol.
    #[error("no `{DECLARATION_SYMBOL}` symbol: not a cl1 plugin")]
    NoDeclaration,
    /// A field of the declaration could not be resolved to a string of the file.
    #[error("the declaration's {0} cannot be read from the file")]
    Unresolved(&'static str),
}

const EM_X86_64: u16 = 62;
const EM_AARCH64: u16 = 183;
const EM_RISCV: u16 = 243;
const SHT_RELA: u32 = 4;
const SHT_NOBITS: u32 = 8;
const SHT_DYNSYM: u32 = 11;
const PT_LOAD: u32 = 1;
const PT_DYNAMIC: u32 = 2;
const PT_NOTE: u32 = 4;
const PT_TLS: u32 = 7;
const PT_GNU_EH_FRAME: u32 = 0x6474_e550;
const PT_GNU_PROPERTY: u32 = 0x6474_e553;
/// The segments the dynamic loader (or the unwinder) reads from the mapped image, besides
/// the `PT_LOAD` segments themselves: each must lie in the file and inside the file-backed
/// part of a `PT_LOAD` segment.
const READ_SEGMENTS: [(u32, &str); 5] = [
    (PT_DYNAMIC, "PT_DYNAMIC"),
    (PT_NOTE, "PT_NOTE"),
    (PT_TLS, "PT_TLS"),
    (PT_GNU_EH_FRAME, "PT_GNU_EH_FRAME"),
    (PT_GNU_PROPERTY, "PT_GNU_PROPERTY"),
];
/// The dynamic-section entries that are addresses the dynamic loader reads, with the entry
/// that gives the size of the table there (else one byte is checked).
const DYNAMIC_TABLES: [(u64, Option<u64>, &str); 16] = [
    (5, Some(10), "DT_STRTAB"),
    (6, None, "DT_SYMTAB"),
    (4, None, "DT_HASH"),
    (0x6fff_fef5, None, "DT_GNU_HASH"),
    (7, Some(8), "DT_RELA"),
    (17, Some(18), "DT_REL"),
    (23, Some(2), "DT_JMPREL"),
    (36, Some(35), "DT_RELR"),
    (25, Some(27), "DT_INIT_ARRAY"),
    (26, Some(28), "DT_FINI_ARRAY"),
    (3, None, "DT_PLTGOT"),
    (12, None, "DT_INIT"),
    (13, None, "DT_FINI"),
    (0x6fff_fff0, None, "DT_VERSYM"),
    (0x6fff_fffc, None, "DT_VERDEF"),
    (0x6fff_fffe, None, "DT_VERNEED"),
];
/// Size of one dynamic-section entry (`d_tag`, `d_val`).
const DYN_SIZE: u64 = 16;
const SYM_SIZE: usize = 24;
const RELA_SIZE: usize = 24;
const SECTION_SIZE: usize = 64;
const SEGMENT_SIZE: usize = 56;
/// Size of the declaration's fields before `register`.
const DECLARATION_PREFIX: u64 = 32;
/// Offset of the dependency versions' pointer (after `register`; ABI version 2 on).
const DEPENDENCIES_FIELD: u64 = 40;

/// Bounds-checked little-endian reads.
#[derive(Clone, Copy)]
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn slice(&self, offset: u64, len: u64) -> Option<&[u8]> {
        let start = usize::try_from(offset).ok()?;
        let end = start.checked_add(usize::try_from(len).ok()?)?;
        self.0.get(start..end)
    }
    fn u16(&self, offset: u64) -> Option<u16> {
        Some(u16::from_le_bytes(self.slice(offset, 2)?.try_into().ok()?))
    }
    fn u32(&self, offset: u64) -> Option<u32> {
        Some(u32::from_le_bytes(self.slice(offset, 4)?.try_into().ok()?))
    }
    fn u64(&self, offset: u64) -> Option<u64> {
        Some(u64::from_le_bytes(self.slice(offset, 8)?.try_into().ok()?))
    }
}

/// One section header (the fields used).
#[derive(Debug, Clone, Copy)]
struct Section {
    kind: u32,
    offset: u64,
    size: u64,
    link: u32,
    entry_size: u64,
}

/// One program header (the fields used).
#[derive(Debug, Clone, Copy)]
struct Segment {
    /// Its index in the program header table.
    index: u64,
    kind: u32,
    offset: u64,
    vaddr: u64,
    file_size: u64,
    mem_size: u64,
}

/// A parsed ELF file: what the reader needs of it.
struct Elf<'a> {
    bytes: Bytes<'a>,
    machine: u16,
    sections: Vec<Section>,
    segments: Vec<Segment>,
}

/// `Ok` if `size` bytes from `offset` lie within a file of `len` bytes, else the
/// [`ElfError::Truncated`] naming `what`.
fn within(len: u64, what: impl Fn() -> String, offset: u64, size: u64) -> Result<(), ElfError> {
    let end = offset
        .checked_add(size)
        .ok_or(ElfError::Malformed("an offset and size overflow"))?;
    if end > len {
        return Err(ElfError::Truncated {
            what: what(),
            end,
            len,
        });
    }
    Ok(())
}

/// The size of a table of `count` entries of `entry_size` bytes.
fn table_size(count: u64, entry_size: u64) -> Result<u64, ElfError> {
    count
        .checked_mul(entry_size)
        .ok_or(ElfError::Malformed("a table size overflows"))
}

/// Entry `i` of a table of `entry_size`-byte entries at `base`: reads of its fields by
/// offset, each an error naming the table (`what`) when it falls outside the file.
struct TableEntry<'a> {
    bytes: Bytes<'a>,
    start: Option<u64>,
    what: &'static str,
}

impl TableEntry<'_> {
    fn at(&self, field: u64) -> Result<u64, ElfError> {
        self.start
            .and_then(|s| s.checked_add(field))
            .ok_or(ElfError::Malformed("tables"))
    }

    fn u32(&self, field: u64) -> Result<u32, ElfError> {
        self.bytes
            .u32(self.at(field)?)
            .ok_or(ElfError::Malformed(self.what))
    }

    fn u64(&self, field: u64) -> Result<u64, ElfError> {
        self.bytes
            .u64(self.at(field)?)
            .ok_or(ElfError::Malformed(self.what))
    }
}

/// The `count` entries of `entry_size` bytes at `base`, in order.
fn table_entries<'a>(
    bytes: Bytes<'a>,
    base: u64,
    count: u64,
    entry_size: u64,
    what: &'static str,
) -> impl Iterator<Item = (u64, TableEntry<'a>)> {
    (0..count).map(move |i| {
        let start = i.checked_mul(entry_size).and_then(|o| base.checked_add(o));
        (i, TableEntry { bytes, start, what })
    })
}

/// The `phnum` program headers of `phentsize` bytes at `phoff` (the table lies in the file).
fn read_segments(
    bytes: Bytes<'_>,
    phoff: u64,
    phnum: u64,
    phentsize: u64,
) -> Result<Vec<Segment>, ElfError> {
    table_entries(bytes, phoff, phnum, phentsize, "program headers")
        .map(|(index, e)| {
            Ok(Segment {
                index,
                kind: e.u32(0)?,
                offset: e.u64(8)?,
                vaddr: e.u64(16)?,
                file_size: e.u64(32)?,
                mem_size: e.u64(40)?,
            })
        })
        .collect()
}

/// The `shnum` section headers of `shentsize` bytes at `shoff` (the table lies in the file).
fn read_sections(
    bytes: Bytes<'_>,
    shoff: u64,
    shnum: u64,
    shentsize: u64,
) -> Result<Vec<Section>, ElfError> {
    table_entries(bytes, shoff, shnum, shentsize, "section headers")
        .map(|(_, e)| {
            Ok(Section {
                kind: e.u32(4)?,
                offset: e.u64(24)?,
                size: e.u64(32)?,
                link: e.u32(40)?,
                entry_size: e.u64(56)?,
            })
        })
        .collect()
}

impl<'a> Elf<'a> {
    /// Parses the headers and checks, in this order, that the program header table, every
    /// `PT_LOAD` segment and every segment the dynamic loader reads ([`READ_SEGMENTS`]), the
    /// section header table and every section with contents lie within the file, that the
    /// segments the loader reads lie inside the loaded ones, and that every table the
    /// dynamic section names ([`DYNAMIC_TABLES`]) does too.
    fn parse(data: &'a [u8]) -> Result<Self, ElfError> {
        let bytes = Bytes(data);
        let len = data.len() as u64;
        if bytes.slice(0, 4) != Some(b"\x7fELF".as_slice()) {
            return Err(ElfError::NotElf);
        }
        let ident = bytes.slice(4, 2).ok_or(ElfError::Malformed("header"))?;
        if ident[0] != 2 {
            return Err(ElfError::Unsupported("not 64-bit"));
        }
        if ident[1] != 1 {
            return Err(ElfError::Unsupported("not little-endian"));
        }
        within(len, || "the ELF header".into(), 0, 64)?;
        let header = |o: u64| ElfError::Malformed(if o < 64 { "header" } else { "tables" });
        let machine = bytes.u16(18).ok_or(header(18))?;
        let phoff = bytes.u64(32).ok_or(header(32))?;
        let shoff = bytes.u64(40).ok_or(header(40))?;
        let phentsize = u64::from(bytes.u16(54).ok_or(header(54))?);
        let phnum = u64::from(bytes.u16(56).ok_or(header(56))?);
        let shentsize = u64::from(bytes.u16(58).ok_or(header(58))?);
        let shnum = u64::from(bytes.u16(60).ok_or(header(60))?);
        if shnum > 0 && shentsize < SECTION_SIZE as u64 {
            return Err(ElfError::Malformed("section header size"));
        }
        if phnum > 0 && phentsize < SEGMENT_SIZE as u64 {
            return Err(ElfError::Malformed("program header size"));
        }
        if phnum > 0 {
            let size = table_size(phnum, phentsize)?;
            within(len, || "the program header table".into(), phoff, size)?;
        }
        let segments = read_segments(bytes, phoff, phnum, phentsize)?;
        for s in segments.iter().filter(|s| s.kind == PT_LOAD) {
            within(
                len,
                || format!("PT_LOAD segment {}", s.index),
                s.offset,
                s.file_size,
            )?;
        }
        if shnum > 0 {
            let size = table_size(shnum, shentsize)?;
            within(len, || "the section header table".into(), shoff, size)?;
        }
        let sections = read_sections(bytes, shoff, shnum, shentsize)?;
        let elf = Self {
            bytes,
            machine,
            sections,
            segments,
        };
        elf.check_read_segments()?;
        for (i, s) in elf.sections.iter().enumerate() {
            if s.kind != 0 && s.kind != SHT_NOBITS {
                within(len, || format!("section {i}"), s.offset, s.size)?;
            }
        }
        elf.check_dynamic_tables()?;
        Ok(elf)
    }

    /// The `PT_LOAD` segments.
    fn loads(&self) -> impl Iterator<Item = &Segment> + '_ {
        self.segments.iter().filter(|s| s.kind == PT_LOAD)
    }

    /// Whether `size` bytes at `vaddr` lie inside one `PT_LOAD` segment: its file-backed
    /// part (`file_backed`), or all its memory.
    fn mapped(&self, vaddr: u64, size: u64, file_backed: bool) -> bool {
        let Some(end) = vaddr.checked_add(size) else {
            return false;
        };
        self.loads().any(|s| {
            let extent = if file_backed { s.file_size } else { s.mem_size };
            vaddr >= s.vaddr && s.vaddr.checked_add(extent).is_some_and(|e| end <= e)
        })
    }

    /// Every segment the loader reads ([`READ_SEGMENTS`]) lies within the file and inside
    /// the file-backed part of a `PT_LOAD` segment.
    fn check_read_segments(&self) -> Result<(), ElfError> {
        let len = self.bytes.0.len() as u64;
        for s in &self.segments {
            let Some((_, name)) = READ_SEGMENTS.iter().find(|(k, _)| *k == s.kind) else {
                continue;
            };
            if s.file_size == 0 {
                continue;
            }
            let what = || format!("the {name} segment (program header {})", s.index);
            within(len, what, s.offset, s.file_size)?;
            if !self.mapped(s.vaddr, s.file_size, true) {
                return Err(ElfError::Unmapped {
                    what: what(),
                    address: s.vaddr,
                    size: s.file_size,
                });
            }
        }
        Ok(())
    }

    /// Every table the dynamic section names ([`DYNAMIC_TABLES`]) lies inside a `PT_LOAD`
    /// segment's memory (the last entry of a tag counts, as for the dynamic loader).
    fn check_dynamic_tables(&self) -> Result<(), ElfError> {
        let Some(dynamic) = self.segments.iter().find(|s| s.kind == PT_DYNAMIC) else {
            return Ok(());
        };
        // The last value of each table's address and size entries.
        let mut addresses = [None; DYNAMIC_TABLES.len()];
        let mut sizes = [None; DYNAMIC_TABLES.len()];
        let mut terminated = false;
        for k in 0..dynamic.file_size / DYN_SIZE {
            let at = dynamic.offset + k * DYN_SIZE;
            let (Some(tag), Some(value)) = (self.bytes.u64(at), self.bytes.u64(at + 8)) else {
                break;
            };
            if tag == 0 {
                terminated = true;
                break;
            }
            for (i, (address_tag, size_tag, _)) in DYNAMIC_TABLES.iter().enumerate() {
                if tag == *address_tag {
                    addresses[i] = Some(value);
                }
                if Some(tag) == *size_tag {
                    sizes[i] = Some(value);
                }
            }
        }
        if !terminated {
            // The dynamic loader reads entries up to DT_NULL, past the segment's end.
            return Err(ElfError::Malformed(
                "the dynamic section has no DT_NULL entry",
            ));
        }
        for (i, (_, _, name)) in DYNAMIC_TABLES.iter().enumerate() {
            let Some(address) = addresses[i] else {
                continue;
            };
            let size = sizes[i].unwrap_or(1);
            if size > 0 && !self.mapped(address, size, false) {
                return Err(ElfError::Unmapped {
                    what: name.to_string(),
                    address,
                    size,
                });
            }
        }
        Ok(())
    }

    /// The file offset of virtual address `vaddr`, if the file holds `len` bytes there.
    fn file_offset(&self, vaddr: u64, len: u64) -> Option<u64> {
        self.loads().find_map(|s| {
            let rel = vaddr.checked_sub(s.vaddr)?;
            (rel.checked_add(len)? <= s.file_size).then(|| s.offset.checked_add(rel))?
        })
    }

    /// The entries of a table section, each `size` bytes, as file offsets.
    fn entries(&self, s: &Section, size: usize) -> impl Iterator<Item = u64> + '_ {
        let step = s.entry_size.max(size as u64);
        let count = if self.bytes.slice(s.offset, s.size).is_some() {
            s.size / step
        } else {
            0
        };
        let offset = s.offset;
        (0..count).filter_map(move |i| offset.checked_add(i.checked_mul(step)?))
    }

    /// `(value, section index)` of dynamic symbol number `index` of `symtab`.
    fn symbol(&self, symtab: &Section, index: u64) -> Option<(u64, u16)> {
        let step = symtab.entry_size.max(SYM_SIZE as u64);
        let at = symtab.offset.checked_add(index.checked_mul(step)?)?;
        if index.checked_mul(step)?.checked_add(SYM_SIZE as u64)? > symtab.size {
            return None;
        }
        Some((self.bytes.u64(at + 8)?, self.bytes.u16(at + 6)?))
    }

    /// The dynamic symbol table, and the address and size of the declaration in it.
    fn declaration_symbol(&self) -> Result<(Section, u64, u64), ElfError> {
        let symtab = self
            .sections
            .iter()
            .find(|s| s.kind == SHT_DYNSYM)
            .copied()
            .ok_or(ElfError::NoDeclaration)?;
        let strtab = usize::try_from(symtab.link)
            .ok()
            .and_then(|i| self.sections.get(i))
            .copied()
            .ok_or(ElfError::Malformed("dynamic string table"))?;
        let strings = self
            .bytes
            .slice(strtab.offset, strtab.size)
            .ok_or(ElfError::Malformed("dynamic string table"))?;
        let wanted = DECLARATION_SYMBOL.as_bytes();
        for at in self.entries(&symtab, SYM_SIZE) {
            let (Some(name), Some(shndx), Some(value), Some(size)) = (
                self.bytes.u32(at),
                self.bytes.u16(at + 6),
                self.bytes.u64(at + 8),
                self.bytes.u64(at + 16),
            ) else {
                continue;
            };
            let Some(tail) = usize::try_from(name).ok().and_then(|n| strings.get(n..)) else {
                continue;
            };
            let matches =
                tail.len() > wanted.len() && tail.starts_with(wanted) && tail[wanted.len()] == 0;
            if matches && shndx != 0 {
                if size < DECLARATION_PREFIX {
                    return Err(ElfError::Malformed("declaration symbol size"));
                }
                return Ok((symtab, value, size));
            }
        }
        Err(ElfError::NoDeclaration)
    }

    /// The relocation types that write `addend` (relative) and `symbol + addend` (absolute).
    fn relocation_types(&self) -> Option<(u32, u32)> {
        match self.machine {
            EM_X86_64 => Some((8, 1)),
            EM_AARCH64 => Some((1027, 257)),
            EM_RISCV => Some((3, 2)),
            _ => None,
        }
    }

    /// The value the dynamic loader stores in the pointer at `vaddr`.
    fn pointer_at(&self, vaddr: u64, symtab: &Section) -> Option<u64> {
        let in_file = self.bytes.u64(self.file_offset(vaddr, 8)?)?;
        if let Some((relative, absolute)) = self.relocation_types() {
            for s in self.sections.iter().filter(|s| s.kind == SHT_RELA) {
                for at in self.entries(s, RELA_SIZE) {
                    if self.bytes.u64(at) != Some(vaddr) {
                        continue;
                    }
                    let info = self.bytes.u64(at + 8)?;
                    let addend = self.bytes.u64(at + 16)?;
                    let kind = (info & 0xffff_ffff) as u32;
                    if kind == relative {
                        return Some(addend);
                    }
                    if kind == absolute {
                        let (value, shndx) = self.symbol(symtab, info >> 32)?;
                        return (shndx != 0).then(|| value.wrapping_add(addend));
                    }
                    return None;
                }
            }
        }
        // No RELA entry: the word in the file is the link-time address (packed `SHT_RELR`
        // relocations and `--apply-dynamic-relocs` keep it there; the loader only adds the
        // load base, which file offsets do not need).
        (in_file != 0).then_some(in_file)
    }

    /// The NUL-terminated string at `vaddr`.
    fn string_at(&self, vaddr: u64) -> Option<String> {
        let offset = self.file_offset(vaddr, 1)?;
        let start = usize::try_from(offset).ok()?;
        let tail = self.bytes.0.get(start..)?;
        let tail = &tail[..tail.len().min(MAX_STRING)];
        let end = tail.iter().position(|&b| b == 0)?;
        std::str::from_utf8(&tail[..end]).ok().map(str::to_string)
    }
}

/// Checks, running nothing, that the dynamic loader can map the bytes of a library file
/// without faulting: the program and section header tables, every `PT_LOAD` segment, every
/// section with contents and the segments the loader reads (dynamic section, TLS image,
/// notes, unwind table) lie within the file; those segments lie inside the loaded ones; and
/// every table the dynamic section names lies inside a loaded segment. A truncated copy
/// fails with [`ElfError::Truncated`] naming the first part that does not fit.
///
/// A file that is not a 64-bit little-endian ELF file passes: the dynamic loader refuses it
/// by its header with its own message, before mapping anything (and on macOS or Windows a
/// library is not ELF at all).
pub fn check_loadable(data: &[u8]) -> Result<(), ElfError> {
    match Elf::parse(data) {
        Ok(_) | Err(ElfError::NotElf | ElfError::Unsupported(_)) => Ok(()),
        Err(e) => Err(e),
    }
}

/// Reads the plugin declaration out of the bytes of a library file, running nothing. A file
/// that [`check_loadable`] refuses is refused here too, with the same error.
pub fn read_declaration(data: &[u8]) -> Result<StaticDeclaration, ElfError> {
    let elf = Elf::parse(data)?;
    let (symtab, address, _size) = elf.declaration_symbol()?;
    let base = elf
        .file_offset(address, DECLARATION_PREFIX)
        .ok_or(ElfError::Malformed(
            "declaration outside the file's segments",
        ))?;
    let abi_version = elf
        .bytes
        .u32(base)
        .ok_or(ElfError::Malformed("declaration"))?;
    let string = |field: u64, what: &'static str| {
        address
            .checked_add(field)
            .and_then(|v| elf.pointer_at(v, &symtab))
            .and_then(|target| elf.string_at(target))
            .ok_or(ElfError::Unresolved(what))
    };
    let dependency_versions = if abi_version == super::declaration::ABI_VERSION {
        Some(string(DEPENDENCIES_FIELD, "dependency versions")?)
    } else {
        None
    };
    Ok(StaticDeclaration {
        abi_version,
        framework_version: string(8, "framework version")?,
        rustc_version: string(16, "compiler version")?,
        name: string(24, "name")?,
        dependency_versions,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn put(data: &mut [u8], at: usize, bytes: &[u8]) {
        data[at..at + bytes.len()].copy_from_slice(bytes);
    }

    /// A minimal plugin-shaped ELF file: one `PT_LOAD` segment mapping the whole file at
    /// address 0x1000, a dynamic symbol table holding the declaration and, with
    /// `relocated`, the three string pointers as `R_X86_64_RELATIVE` relocations (the words
    /// in the file zero, as lld writes them); without, the pointers in the file.
    fn synthetic(abi: u32, strings: [&str; 4], relocated: bool) -> Vec<u8> {
        const BASE: u64 = 0x1000;
        let mut data = vec![0u8; 64 + 56];
        let mut text = Vec::new();
        let mut string_at = Vec::new();
        for s in strings {
            string_at.push(BASE + (data.len() + text.len()) as u64);
            text.extend_from_slice(s.as_bytes());
            text.push(0);
        }
        data.extend_from_slice(&text);
        let dynstr = data.len();
        data.extend_from_slice(b"\0CL1_PLUGIN_DECLARATION\0");
        data.resize(data.len().next_multiple_of(8), 0);
        let decl = data.len();
        data.extend_from_slice(&abi.to_le_bytes());
        data.extend_from_slice(&[0; 4]);
        for (k, &p) in string_at.iter().enumerate() {
            if k == 3 {
                data.extend_from_slice(&[0; 8]); // `register`, at 32
            }
            data.extend_from_slice(&(if relocated { 0 } else { p }).to_le_bytes());
        }
        let dynsym = data.len();
        data.extend_from_slice(&[0; 24]);
        let mut sym = [0u8; 24];
        put(&mut sym, 0, &1u32.to_le_bytes());
        put(&mut sym, 6, &7u16.to_le_bytes());
        put(&mut sym, 8, &(BASE + decl as u64).to_le_bytes());
        put(&mut sym, 16, &48u64.to_le_bytes());
        data.extend_from_slice(&sym);
        let rela = data.len();
        if relocated {
            for (&p, field) in string_at.iter().zip([8u64, 16, 24, DEPENDENCIES_FIELD]) {
                data.extend_from_slice(&(BASE + decl as u64 + field).to_le_bytes());
                data.extend_from_slice(&8u64.to_le_bytes());
                data.extend_from_slice(&p.to_le_bytes());
            }
        }
        let rela_size = data.len() - rela;
        let shoff = data.len();
        let sections: [(u32, usize, usize, u32, u64); 4] = [
            (0, 0, 0, 0, 0),
            (SHT_DYNSYM, dynsym, 48, 2, 24),
            (3, dynstr, 24, 0, 0),
            (SHT_RELA, rela, rela_size, 1, 24),
        ];
        for (kind, offset, size, link, entsize) in sections {
            let mut h = [0u8; 64];
            put(&mut h, 4, &kind.to_le_bytes());
            put(&mut h, 24, &(offset as u64).to_le_bytes());
            put(&mut h, 32, &(size as u64).to_le_bytes());
            put(&mut h, 40, &link.to_le_bytes());
            put(&mut h, 56, &entsize.to_le_bytes());
            data.extend_from_slice(&h);
        }
        let total = data.len() as u64;
        put(&mut data, 0, b"\x7fELF\x02\x01\x01");
        put(&mut data, 16, &3u16.to_le_bytes());
        put(&mut data, 18, &EM_X86_64.to_le_bytes());
        put(&mut data, 32, &64u64.to_le_bytes());
        put(&mut data, 40, &(shoff as u64).to_le_bytes());
        put(&mut data, 52, &64u16.to_le_bytes());
        put(&mut data, 54, &56u16.to_le_bytes());
        put(&mut data, 56, &1u16.to_le_bytes());
        put(&mut data, 58, &64u16.to_le_bytes());
        put(&mut data, 60, &4u16.to_le_bytes());
        put(&mut data, 64, &PT_LOAD.to_le_bytes());
        put(&mut data, 64 + 16, &BASE.to_le_bytes());
        put(&mut data, 64 + 32, &total.to_le_bytes());
        put(&mut data, 64 + 40, &total.to_le_bytes());
        data
    }

    const STRINGS: [&str; 4] = [
        "0.1.0+src.0123456789abcdef",
        "rustc 1.95.0",
        "demo",
        "nalgebra 0.35.0",
    ];

    const ABI: u32 = super::super::declaration::ABI_VERSION;

    fn expected(abi: u32) -> StaticDeclaration {
        StaticDeclaration {
            abi_version: abi,
            framework_version: STRINGS[0].into(),
            rustc_version: STRINGS[1].into(),
            name: STRINGS[2].into(),
            dependency_versions: (abi == ABI).then(|| STRINGS[3].into()),
        }
    }

    #[test]
    fn the_declaration_is_read_through_its_relocations() {
        for abi in [ABI, 7] {
            assert_eq!(
                read_declaration(&synthetic(abi, STRINGS, true)),
                Ok(expected(abi))
            );
        }
    }

    #[test]
    fn without_relocations_the_words_in_the_file_are_the_addresses() {
        for abi in [ABI, 1] {
            assert_eq!(
                read_declaration(&synthetic(abi, STRINGS, false)),
                Ok(expected(abi))
            );
        }
    }

    #[test]
    fn a_missing_symbol_or_a_dangling_pointer_is_an_error() {
        let mut data = synthetic(ABI, STRINGS, true);
        let at = data
            .windows(4)
            .position(|w| w == b"CL1_")
            .expect("the symbol name");
        data[at] = b'X';
        assert_eq!(read_declaration(&data), Err(ElfError::NoDeclaration));
        // The name's (the third) and the dependency versions' (the fourth) relocations point
        // past the end of the file.
        for (k, what) in [(2, "name"), (3, "dependency versions")] {
            let mut data = synthetic(ABI, STRINGS, true);
            let shoff = u64::from_le_bytes(data[40..48].try_into().unwrap()) as usize;
            let rela = u64::from_le_bytes(data[shoff + 3 * 64 + 24..][..8].try_into().unwrap());
            let addend = rela as usize + k * 24 + 16;
            put(&mut data, addend, &u64::MAX.to_le_bytes());
            assert_eq!(read_declaration(&data), Err(ElfError::Unresolved(what)));
        }
    }

    #[test]
    fn non_elf_and_foreign_flavours_are_errors() {
        assert_eq!(read_declaration(b""), Err(ElfError::NotElf));
        assert_eq!(read_declaration(b"MZ\x90\x00"), Err(ElfError::NotElf));
        let mut elf32 = b"\x7fELF\x01\x01".to_vec();
        elf32.resize(64, 0);
        assert_eq!(
            read_declaration(&elf32),
            Err(ElfError::Unsupported("not 64-bit"))
        );
        let mut big = b"\x7fELF\x02\x02".to_vec();
        big.resize(64, 0);
        assert_eq!(
            read_declaration(&big),
            Err(ElfError::Unsupported("not little-endian"))
        );
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn a_real_elf_file_without_the_symbol_is_not_a_plugin() {
        let bytes = std::fs::read(std::env::current_exe().unwrap()).unwrap();
        assert_eq!(read_declaration(&bytes), Err(ElfError::NoDeclaration));
        assert_eq!(check_loadable(&bytes), Ok(()));
        // Cut inside its code: a `PT_LOAD` segment no longer fits.
        let cut = &bytes[..bytes.len() / 100];
        match check_loadable(cut) {
            Err(ElfError::Truncated { what, len, .. }) => {
                assert!(what.starts_with("PT_LOAD segment "), "{what}");
                assert_eq!(len, cut.len() as u64);
            }
            other => panic!("expected a truncated segment, got {other:?}"),
        }
    }

    /// `u64` fields of the synthetic file's first program header (`PT_LOAD`) and header.
    const PH_FILESZ: usize = 64 + 32;
    const E_SHOFF: usize = 40;
    const E_PHNUM: usize = 56;

    #[test]
    fn a_part_past_the_end_is_truncated_naming_it_and_both_sizes() {
        let good = synthetic(ABI, STRINGS, true);
        let len = good.len() as u64;
        assert_eq!(check_loadable(&good), Ok(()));
        let truncated = |edit: &dyn Fn(&mut Vec<u8>)| {
            let mut data = good.clone();
            edit(&mut data);
            let e = check_loadable(&data).unwrap_err();
            // The declaration reader refuses it with the same error.
            assert_eq!(read_declaration(&data), Err(e.clone()));
            e.to_string()
        };
        // The segment is longer than the file (the file was cut after linking).
        let text = truncated(&|d| put(d, PH_FILESZ, &(len + 100).to_le_bytes()));
        assert_eq!(
            text,
            format!(
                "truncated: PT_LOAD segment 0 ends at byte {}, the file has {len} bytes",
                len + 100
            )
        );
        // The program header table (1000 entries), the section header table, a section.
        let text = truncated(&|d| put(d, E_PHNUM, &1000u16.to_le_bytes()));
        assert!(
            text.starts_with("truncated: the program header table ends at byte 56064,"),
            "{text}"
        );
        let text = truncated(&|d| put(d, E_SHOFF, &(len - 64).to_le_bytes()));
        assert_eq!(
            text,
            format!(
                "truncated: the section header table ends at byte {}, the file has {len} bytes",
                len + 192
            )
        );
        let shoff = u64::from_le_bytes(good[E_SHOFF..][..8].try_into().unwrap()) as usize;
        let text = truncated(&|d| put(d, shoff + 2 * 64 + 32, &len.to_le_bytes()));
        assert!(
            text.starts_with("truncated: section 2 ends at byte "),
            "{text}"
        );
        // A segment whose offset and size overflow is malformed, not truncated.
        assert_eq!(
            truncated(&|d| {
                put(d, PH_FILESZ - 24, &1u64.to_le_bytes()); // p_offset
                put(d, PH_FILESZ, &u64::MAX.to_le_bytes());
            }),
            "malformed ELF file: an offset and size overflow"
        );
        // A file cut anywhere inside its segment is refused, never accepted.
        for cut in [65, 200, good.len() / 2, good.len() - 1] {
            assert!(
                matches!(
                    check_loadable(&good[..cut]),
                    Err(ElfError::Truncated { .. })
                ),
                "cut at {cut}"
            );
        }
    }

    /// A file of one `PT_LOAD` segment (the whole file at 0x1000, plus 0x100 bytes of
    /// `.bss`) and a `PT_DYNAMIC` segment holding `dynamic` and DT_NULL (without
    /// `terminated`, no DT_NULL), no sections.
    fn with_dynamic(dynamic: &[(u64, u64)], terminated: bool) -> Vec<u8> {
        let mut data = vec![0u8; 64 + 2 * 56];
        let at = data.len();
        for &(tag, value) in dynamic.iter().chain(terminated.then_some(&(0, 0))) {
            data.extend_from_slice(&tag.to_le_bytes());
            data.extend_from_slice(&value.to_le_bytes());
        }
        let dynamic_size = (data.len() - at) as u64;
        data.resize(data.len() + 64, 0);
        let total = data.len() as u64;
        put(&mut data, 0, b"\x7fELF\x02\x01\x01");
        put(&mut data, 18, &EM_X86_64.to_le_bytes());
        put(&mut data, 32, &64u64.to_le_bytes());
        put(&mut data, 54, &56u16.to_le_bytes());
        put(&mut data, E_PHNUM, &2u16.to_le_bytes());
        for (k, (kind, offset, filesz, memsz)) in [
            (PT_LOAD, 0, total, total + 0x100),
            (PT_DYNAMIC, at as u64, dynamic_size, dynamic_size),
        ]
        .into_iter()
        .enumerate()
        {
            let h = 64 + 56 * k;
            put(&mut data, h, &kind.to_le_bytes());
            put(&mut data, h + 8, &offset.to_le_bytes());
            put(&mut data, h + 16, &(0x1000 + offset).to_le_bytes());
            put(&mut data, h + 32, &filesz.to_le_bytes());
            put(&mut data, h + 40, &memsz.to_le_bytes());
        }
        data
    }

    #[test]
    fn the_dynamic_segment_and_its_tables_lie_inside_the_loaded_segments() {
        const STRTAB: u64 = 5;
        const STRSZ: u64 = 10;
        const RELA: u64 = 7;
        const RELASZ: u64 = 8;
        // In the file, and in the `.bss` part of the segment's memory: both mapped.
        let good = with_dynamic(&[(STRTAB, 0x1000 + 200), (STRSZ, 16), (RELA, 0x1180)], true);
        assert_eq!(check_loadable(&good), Ok(()));
        assert_eq!(read_declaration(&good), Err(ElfError::NoDeclaration));
        let unmapped = |dynamic: &[(u64, u64)]| check_loadable(&with_dynamic(dynamic, true));
        assert_eq!(
            unmapped(&[(STRTAB, 0x9000), (STRSZ, 16)]),
            Err(ElfError::Unmapped {
                what: "DT_STRTAB".into(),
                address: 0x9000,
                size: 16
            })
        );
        // The table starts inside the segment but its size runs past it.
        let e = unmapped(&[(RELA, 0x1000), (RELASZ, 1 << 40)]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "malformed ELF file: DT_RELA at address 0x1000 (1099511627776 bytes) lies outside the loaded segments"
        );
        // No DT_NULL: the dynamic loader would read past the segment.
        assert_eq!(
            check_loadable(&with_dynamic(&[(STRTAB, 0x1000)], false)),
            Err(ElfError::Malformed(
                "the dynamic section has no DT_NULL entry"
            ))
        );
        // The dynamic segment itself: at an address nothing maps, or past the end of the file.
        let mut data = good.clone();
        put(&mut data, 64 + 56 + 16, &0x8000u64.to_le_bytes());
        assert_eq!(
            check_loadable(&data).unwrap_err().to_string(),
            "malformed ELF file: the PT_DYNAMIC segment (program header 1) at address 0x8000 (64 bytes) lies outside the loaded segments"
        );
        let mut data = good.clone();
        put(
            &mut data,
            64 + 56 + 8,
            &(good.len() as u64 - 8).to_le_bytes(),
        );
        assert!(
            matches!(check_loadable(&data), Err(ElfError::Truncated { what, .. }) if what == "the PT_DYNAMIC segment (program header 1)")
        );
    }

    #[test]
    fn what_the_dynamic_loader_refuses_by_its_header_passes_the_check() {
        assert_eq!(check_loadable(b"MZ\x90\x00"), Ok(()));
        let mut elf32 = b"\x7fELF\x01\x01".to_vec();
        elf32.resize(64, 0);
        assert_eq!(check_loadable(&elf32), Ok(()));
        // A 64-bit ELF file shorter than its header is truncated.
        assert!(matches!(
            check_loadable(b"\x7fELF\x02\x01\x01\x00"),
            Err(ElfError::Truncated {
                end: 64,
                len: 8,
                ..
            })
        ));
    }

    #[test]
    fn every_truncation_is_an_error_not_a_panic() {
        let data = synthetic(ABI, STRINGS, true);
        for cut in 0..data.len() {
            assert!(read_declaration(&data[..cut]).is_err(), "cut at {cut}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

        /// Any corruption of a plugin-shaped file: a result or an error, never a panic.
        #[test]
        fn corrupted_files_never_panic(
            edits in proptest::collection::vec((any::<u16>(), any::<u8>()), 1..16),
            relocated in any::<bool>(),
        ) {
            let mut data = synthetic(ABI, STRINGS, relocated);
            let len = data.len();
            for (at, value) in edits {
                data[usize::from(at) % len] = value;
            }
            let _ = read_declaration(&data);
            let _ = check_loadable(&data);
        }
    }
}
