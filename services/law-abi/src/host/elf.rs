//! The structural check of a shared library before the dynamic loader maps it: an ELF64
//! little-endian x86-64 shared object whose every table and every loaded segment lies
//! inside the bytes we have.
//!
//! Why: the loader maps segments by their file offsets and trusts the headers. A plugin
//! cut short (a copy that stopped, a file truncated while it was being installed) has
//! headers that point past its end, and the first touch of such a page raises SIGBUS in
//! the controller — the whole process dies, not just the law. A truncated file whose
//! loaded segments are whole but whose section table is gone (cut by a megabyte of debug
//! information) is refused too: a complete shared object ends with its section table, so
//! a missing one means the file is not what its builder wrote.
//!
//! The check reads only the ELF header and the program and section header tables, through
//! [`ElfSource::read_at`], so it runs on the sealed private copy the loader will map
//! (`private_copy`) without holding a second copy in memory.

use std::fmt;

/// ELF header size of ELF64, bytes.
const EHDR_SIZE: u64 = 64;
/// Program header entry size of ELF64, bytes.
const PHDR_SIZE: u64 = 56;
/// Section header entry size of ELF64, bytes.
const SHDR_SIZE: u64 = 64;
/// Largest program header count accepted (the loader itself refuses far fewer).
const MAX_PROGRAM_HEADERS: u64 = 4096;
/// Largest section header count accepted.
const MAX_SECTION_HEADERS: u64 = 65_535;

/// `e_type` of a shared object (and of a position-independent executable).
const ET_DYN: u16 = 3;
/// `e_machine` of x86-64.
const EM_X86_64: u16 = 62;
/// `p_type` of a loadable segment.
const PT_LOAD: u32 = 1;
/// `p_type` of the dynamic segment.
const PT_DYNAMIC: u32 = 2;
/// `sh_type` of a section without file content (`.bss`).
const SHT_NOBITS: u32 = 8;

/// Where the bytes of the file come from.
pub(crate) trait ElfSource {
    /// Fills `buf` from `offset`; an error when fewer bytes exist.
    fn read_at(&self, buf: &mut [u8], offset: u64) -> std::io::Result<()>;
}

impl ElfSource for [u8] {
    fn read_at(&self, buf: &mut [u8], offset: u64) -> std::io::Result<()> {
        let start = usize::try_from(offset).ok();
        let end = start.and_then(|s| s.checked_add(buf.len()));
        match (start, end) {
            (Some(s), Some(e)) if e <= self.len() => {
                buf.copy_from_slice(&self[s..e]);
                Ok(())
            }
            _ => Err(std::io::Error::from(std::io::ErrorKind::UnexpectedEof)),
        }
    }
}

impl ElfSource for std::fs::File {
    fn read_at(&self, buf: &mut [u8], offset: u64) -> std::io::Result<()> {
        std::os::unix::fs::FileExt::read_exact_at(self, buf, offset)
    }
}

/// Why a file is not a loadable shared object for this machine.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ElfProblem {
    /// Shorter than an ELF header, or without the ELF magic.
    NotElf,
    /// Not 64-bit little-endian ELF version 1.
    WrongClass(&'static str),
    /// Not a shared object.
    NotSharedObject {
        /// `e_type`.
        e_type: u16,
    },
    /// Built for another processor.
    WrongMachine {
        /// `e_machine`.
        e_machine: u16,
    },
    /// A header field that no sane linker writes.
    BadHeader(&'static str),
    /// A table or segment reaches past the end of the file.
    Truncated {
        /// What it is (`program header table`, `loadable segment 2`, …).
        what: String,
        /// Where it ends, bytes.
        end: u64,
        /// The file's size, bytes.
        size: u64,
    },
    /// No dynamic segment: not something `dlopen` can link.
    NoDynamicSegment,
}

impl fmt::Display for ElfProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ElfProblem::NotElf => write!(f, "it is not an ELF file"),
            ElfProblem::WrongClass(what) => {
                write!(f, "it is not a 64-bit little-endian ELF file ({what})")
            }
            ElfProblem::NotSharedObject { e_type } => {
                write!(
                    f,
                    "it is not a shared object (ELF type {e_type}, a shared object is 3)"
                )
            }
            ElfProblem::WrongMachine { e_machine } => write!(
                f,
                "it is built for another processor (ELF machine {e_machine}; x86-64 is 62)"
            ),
            ElfProblem::BadHeader(what) => write!(f, "its ELF header is damaged ({what})"),
            ElfProblem::Truncated { what, end, size } => write!(
                f,
                "it is truncated: its {what} ends at byte {end} but the file has {size} bytes"
            ),
            ElfProblem::NoDynamicSegment => {
                write!(
                    f,
                    "it has no dynamic segment, so it is not a shared library"
                )
            }
        }
    }
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap_or([0; 4]))
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap_or([0; 8]))
}

/// `offset + count·entry`, or a truncation at `u64::MAX` when it overflows.
fn table_end(offset: u64, count: u64, entry: u64) -> u64 {
    count
        .checked_mul(entry)
        .and_then(|n| offset.checked_add(n))
        .unwrap_or(u64::MAX)
}

fn within(what: impl Into<String>, end: u64, size: u64) -> Result<(), ElfProblem> {
    if end > size {
        return Err(ElfProblem::Truncated {
            what: what.into(),
            end,
            size,
        });
    }
    Ok(())
}

/// Checks that the `size` bytes of `source` are a whole ELF64 x86-64 shared object.
pub(crate) fn check_shared_object<S: ElfSource + ?Sized>(
    source: &S,
    size: u64,
) -> Result<(), ElfProblem> {
    if size < EHDR_SIZE {
        return Err(ElfProblem::NotElf);
    }
    let mut ehdr = [0u8; EHDR_SIZE as usize];
    source
        .read_at(&mut ehdr, 0)
        .map_err(|_| ElfProblem::NotElf)?;
    if ehdr[..4] != *b"\x7fELF" {
        return Err(ElfProblem::NotElf);
    }
    if ehdr[4] != 2 {
        return Err(ElfProblem::WrongClass("class is not 64-bit"));
    }
    if ehdr[5] != 1 {
        return Err(ElfProblem::WrongClass("data is not little-endian"));
    }
    if ehdr[6] != 1 || u32_at(&ehdr, 20) != 1 {
        return Err(ElfProblem::WrongClass("version is not 1"));
    }
    let e_type = u16_at(&ehdr, 16);
    if e_type != ET_DYN {
        return Err(ElfProblem::NotSharedObject { e_type });
    }
    let e_machine = u16_at(&ehdr, 18);
    if e_machine != EM_X86_64 {
        return Err(ElfProblem::WrongMachine { e_machine });
    }
    let phoff = u64_at(&ehdr, 32);
    let shoff = u64_at(&ehdr, 40);
    let ehsize = u64::from(u16_at(&ehdr, 52));
    let phentsize = u64::from(u16_at(&ehdr, 54));
    let phnum = u64::from(u16_at(&ehdr, 56));
    let shentsize = u64::from(u16_at(&ehdr, 58));
    let shnum = u64::from(u16_at(&ehdr, 60));
    let shstrndx = u64::from(u16_at(&ehdr, 62));
    if ehsize != EHDR_SIZE {
        return Err(ElfProblem::BadHeader("ELF header size is not 64"));
    }
    if phentsize != PHDR_SIZE || phnum == 0 || phnum > MAX_PROGRAM_HEADERS {
        return Err(ElfProblem::BadHeader("program header table"));
    }
    within(
        "program header table",
        table_end(phoff, phnum, PHDR_SIZE),
        size,
    )?;

    let mut dynamic = false;
    let mut loads = 0u32;
    let mut phdr = [0u8; PHDR_SIZE as usize];
    for i in 0..phnum {
        source
            .read_at(&mut phdr, phoff + i * PHDR_SIZE)
            .map_err(|_| ElfProblem::BadHeader("program header unreadable"))?;
        let p_type = u32_at(&phdr, 0);
        let p_offset = u64_at(&phdr, 8);
        let p_filesz = u64_at(&phdr, 32);
        let p_memsz = u64_at(&phdr, 40);
        let end = p_offset.saturating_add(p_filesz);
        match p_type {
            PT_LOAD => {
                loads += 1;
                if p_filesz > p_memsz {
                    return Err(ElfProblem::BadHeader(
                        "a loadable segment is larger in the file than in memory",
                    ));
                }
                within(format!("loadable segment {loads}"), end, size)?;
            }
            PT_DYNAMIC => {
                dynamic = true;
                within("dynamic segment", end, size)?;
            }
            _ => {}
        }
    }
    if loads == 0 {
        return Err(ElfProblem::BadHeader("no loadable segment"));
    }
    if !dynamic {
        return Err(ElfProblem::NoDynamicSegment);
    }

    // A linker writes the section header table last; a file without it was cut short.
    if shoff == 0 || shnum == 0 {
        return Err(ElfProblem::BadHeader("no section header table"));
    }
    if shentsize != SHDR_SIZE || shnum > MAX_SECTION_HEADERS || shstrndx >= shnum {
        return Err(ElfProblem::BadHeader("section header table"));
    }
    within(
        "section header table",
        table_end(shoff, shnum, SHDR_SIZE),
        size,
    )?;
    let mut shdr = [0u8; SHDR_SIZE as usize];
    for i in 0..shnum {
        source
            .read_at(&mut shdr, shoff + i * SHDR_SIZE)
            .map_err(|_| ElfProblem::BadHeader("section header unreadable"))?;
        if u32_at(&shdr, 4) == SHT_NOBITS {
            continue;
        }
        let sh_offset = u64_at(&shdr, 24);
        let sh_size = u64_at(&shdr, 32);
        let end = sh_offset.saturating_add(sh_size);
        within(format!("section {i}"), end, size)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The test binary itself: an x86-64 ELF, a position-independent executable (ET_DYN)
    /// with a dynamic segment and a section table, like a shared object.
    fn own_image() -> Vec<u8> {
        std::fs::read(std::env::current_exe().unwrap()).unwrap()
    }

    #[test]
    fn a_whole_image_passes_and_every_cut_of_it_fails() {
        let image = own_image();
        let size = image.len() as u64;
        assert_eq!(check_shared_object(&image[..], size), Ok(()));
        for cut in [
            0usize,
            10,
            63,
            64,
            200,
            20_000,
            image.len() / 2,
            image.len() - 1,
        ] {
            let part = &image[..cut];
            let result = check_shared_object(part, cut as u64);
            assert!(result.is_err(), "cut at {cut} bytes passed");
        }
    }

    #[test]
    fn a_cut_names_what_it_cut() {
        let image = own_image();
        let cut = image.len() - 1;
        match check_shared_object(&image[..cut], cut as u64) {
            Err(ElfProblem::Truncated { what, end, size }) => {
                assert!(what.contains("section"), "{what}");
                assert!(end > size);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn foreign_files_are_named_for_what_they_are() {
        let mut image = own_image();
        let size = image.len() as u64;
        assert_eq!(
            check_shared_object(&b"#!/bin/sh\necho hi\n".repeat(8)[..], 152),
            Err(ElfProblem::NotElf)
        );
        image[18] = 183; // EM_AARCH64
        assert_eq!(
            check_shared_object(&image[..], size),
            Err(ElfProblem::WrongMachine { e_machine: 183 })
        );
        image[18] = 62;
        image[16] = 2; // ET_EXEC
        assert_eq!(
            check_shared_object(&image[..], size),
            Err(ElfProblem::NotSharedObject { e_type: 2 })
        );
        image[16] = 3;
        image[4] = 1; // ELFCLASS32
        assert!(matches!(
            check_shared_object(&image[..], size),
            Err(ElfProblem::WrongClass(_))
        ));
    }

    #[test]
    fn an_offset_that_overflows_is_a_truncation() {
        let mut image = own_image();
        let size = image.len() as u64;
        image[40..48].copy_from_slice(&u64::MAX.to_le_bytes()); // e_shoff
        assert!(matches!(
            check_shared_object(&image[..], size),
            Err(ElfProblem::Truncated { end: u64::MAX, .. })
        ));
    }
}
