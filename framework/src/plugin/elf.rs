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
const SHT_DYNSYM: u32 = 11;
const PT_LOAD: u32 = 1;
const SYM_SIZE: usize = 24;
const RELA_SIZE: usize = 24;
const SECTION_SIZE: usize = 64;
const SEGMENT_SIZE: usize = 56;
/// Size of the declaration's fields before `register`.
const DECLARATION_PREFIX: u64 = 32;
/// Offset of the dependency versions' pointer (after `register`; ABI version 2 on).
const DEPENDENCIES_FIELD: u64 = 40;

/// Bounds-checked little-endian reads.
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

/// One `PT_LOAD` segment.
#[derive(Debug, Clone, Copy)]
struct Segment {
    offset: u64,
    vaddr: u64,
    file_size: u64,
}

/// A parsed ELF file: what the reader needs of it.
struct Elf<'a> {
    bytes: Bytes<'a>,
    machine: u16,
    sections: Vec<Section>,
    segments: Vec<Segment>,
}

impl<'a> Elf<'a> {
    fn parse(data: &'a [u8]) -> Result<Self, ElfError> {
        let bytes = Bytes(data);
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
        let at = |base: u64, i: u64, size: u64, field: u64| {
            base.checked_add(i.checked_mul(size)?)?.checked_add(field)
        };
        let mut sections = Vec::new();
        for i in 0..shnum {
            let field = |f: u64| at(shoff, i, shentsize, f).ok_or(ElfError::Malformed("tables"));
            let read32 = |f| {
                bytes
                    .u32(field(f)?)
                    .ok_or(ElfError::Malformed("section headers"))
            };
            let read64 = |f| {
                bytes
                    .u64(field(f)?)
                    .ok_or(ElfError::Malformed("section headers"))
            };
            sections.push(Section {
                kind: read32(4)?,
                offset: read64(24)?,
                size: read64(32)?,
                link: read32(40)?,
                entry_size: read64(56)?,
            });
        }
        let mut segments = Vec::new();
        for i in 0..phnum {
            let field = |f: u64| at(phoff, i, phentsize, f).ok_or(ElfError::Malformed("tables"));
            let read32 = |f| {
                bytes
                    .u32(field(f)?)
                    .ok_or(ElfError::Malformed("program headers"))
            };
            let read64 = |f| {
                bytes
                    .u64(field(f)?)
                    .ok_or(ElfError::Malformed("program headers"))
            };
            if read32(0)? == PT_LOAD {
                segments.push(Segment {
                    offset: read64(8)?,
                    vaddr: read64(16)?,
                    file_size: read64(32)?,
                });
            }
        }
        Ok(Self {
            bytes,
            machine,
            sections,
            segments,
        })
    }

    /// The file offset of virtual address `vaddr`, if the file holds `len` bytes there.
    fn file_offset(&self, vaddr: u64, len: u64) -> Option<u64> {
        self.segments.iter().find_map(|s| {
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

/// Reads the plugin declaration out of the bytes of a library file, running nothing.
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
        }
    }
}
