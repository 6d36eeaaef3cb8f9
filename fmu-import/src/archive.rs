//! The FMU file: a zip archive read with limits (no declared size is trusted: the bytes read are
//! counted), its `modelDescription.xml`, and the part of it a run needs unpacked into a temporary
//! folder that is removed when the damper is dropped.

use crate::description::FmiVersion;
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

/// The largest `modelDescription.xml` read, bytes. Large FMUs' descriptions are a few MB; the
/// limit keeps a hostile file from sizing an allocation.
pub(crate) const MAX_DESCRIPTION_BYTES: u64 = 64 << 20;
/// The most bytes unpacked from one FMU (its binary for this platform and `resources/`).
pub(crate) const MAX_UNPACKED_BYTES: u64 = 1 << 30;

/// This platform's folder under `binaries/` and its shared-library suffix: FMI 2.0 §2.1.8
/// (`linux64`, `win64`, …), FMI 3.0 §2.5.1.4 (the platform tuple `<arch>-<os>`: `x86_64-linux`,
/// `aarch64-darwin`, …).
pub(crate) fn platform(version: FmiVersion) -> (String, &'static str) {
    let (os, arch) = (std::env::consts::OS, std::env::consts::ARCH);
    let folder = match version {
        FmiVersion::V2 => match (os, arch) {
            ("linux", "x86") => "linux32",
            ("linux", _) => "linux64",
            ("windows", "x86") => "win32",
            ("windows", _) => "win64",
            ("macos", _) => "darwin64",
            _ => "unknown",
        }
        .to_string(),
        // Rust's architecture names are FMI 3.0's (x86_64, x86, aarch64); macOS is `darwin`.
        FmiVersion::V3 => format!("{arch}-{}", if os == "macos" { "darwin" } else { os }),
    };
    (folder, std::env::consts::DLL_SUFFIX)
}

/// The path inside the FMU of the shared library of `model_identifier` for this platform.
pub(crate) fn library_entry(version: FmiVersion, model_identifier: &str) -> String {
    let (folder, suffix) = platform(version);
    format!("binaries/{folder}/{model_identifier}{suffix}")
}

/// An opened FMU archive.
pub(crate) struct Archive {
    zip: zip::ZipArchive<File>,
}

impl Archive {
    pub(crate) fn open(path: &Path) -> Result<Self, String> {
        let f = File::open(path).map_err(|e| format!("not a readable FMU ({e})"))?;
        let zip = zip::ZipArchive::new(f).map_err(|e| format!("not a readable FMU ({e})"))?;
        Ok(Self { zip })
    }

    /// Whether the archive has an entry of this name.
    pub(crate) fn has(&self, name: &str) -> bool {
        self.zip.index_for_name(name).is_some()
    }

    /// `modelDescription.xml` as text, at most [`MAX_DESCRIPTION_BYTES`].
    pub(crate) fn model_description(&mut self) -> Result<String, String> {
        let entry = self
            .zip
            .by_name("modelDescription.xml")
            .map_err(|e| format!("not a readable FMU (modelDescription.xml: {e})"))?;
        let mut bytes = Vec::new();
        entry
            .take(MAX_DESCRIPTION_BYTES + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| format!("not a readable FMU (modelDescription.xml: {e})"))?;
        if bytes.len() as u64 > MAX_DESCRIPTION_BYTES {
            return Err(format!(
                "not a readable FMU (modelDescription.xml is larger than {} MiB)",
                MAX_DESCRIPTION_BYTES >> 20
            ));
        }
        String::from_utf8(bytes)
            .map_err(|e| format!("not a readable FMU (modelDescription.xml is not UTF-8: {e})"))
    }

    /// The sizes the archive declares for what a run unpacks (this platform's binaries, in the
    /// folder of the FMU's FMI version, and
    /// `resources/`) are within [`MAX_UNPACKED_BYTES`]: checked before a run and before
    /// unpacking (a zip bomb declares its size honestly; one that lies is stopped by the count
    /// while unpacking).
    pub(crate) fn check_declared_size(&mut self, version: FmiVersion) -> Result<(), String> {
        let (folder, _) = platform(version);
        let binaries = format!("binaries/{folder}/");
        let mut declared = 0u64;
        for i in 0..self.zip.len() {
            let entry = self
                .zip
                .by_index_raw(i)
                .map_err(|e| format!("not a readable FMU ({e})"))?;
            let raw = entry.name().unwrap_or_default();
            if raw.starts_with(&binaries) || raw.starts_with("resources/") {
                declared = declared.saturating_add(entry.size());
            }
        }
        if declared > MAX_UNPACKED_BYTES {
            return Err(format!(
                "unpacks to {declared} bytes, more than {} MiB (limit of one FMU)",
                MAX_UNPACKED_BYTES >> 20
            ));
        }
        Ok(())
    }

    /// The library entry `name` is a shared library this process can load: a regular file of
    /// the archive (not a symbolic link, which could point outside it) that starts with this
    /// platform's shared-object header. Read without unpacking or loading anything: the check
    /// before a run (such FMUs failed only after the run's start).
    pub(crate) fn check_library(&mut self, name: &str) -> Result<(), String> {
        let mut entry = self
            .zip
            .by_name(name)
            .map_err(|e| format!("not a readable FMU ({name}: {e})"))?;
        if entry.is_symlink() {
            return Err(format!(
                "{name} is a symbolic link, not a library in the archive (it may point outside the FMU)"
            ));
        }
        let mut head = [0u8; 20];
        let n = (&mut entry)
            .take(head.len() as u64)
            .read(&mut head)
            .map_err(|e| format!("not a readable FMU ({name}: {e})"))?;
        shared_object_header(&head[..n])
            .map_err(|why| format!("{name} is not a loadable library: {why}"))
    }

    /// Unpacks the entries under `binaries/<this platform>/` (the folder of the FMU's FMI
    /// version: only this platform's binary) and `resources/` into `dir`, at
    /// most [`MAX_UNPACKED_BYTES`] in all (the sizes the archive declares are checked before
    /// anything is written, the bytes written are counted); entries whose names leave `dir`, and
    /// symbolic links, are refused.
    pub(crate) fn unpack_runtime(&mut self, dir: &Path, version: FmiVersion) -> Result<(), String> {
        let (folder, _) = platform(version);
        let binaries = format!("binaries/{folder}/");
        self.check_declared_size(version)?;
        let mut left = MAX_UNPACKED_BYTES;
        for i in 0..self.zip.len() {
            let mut entry = self
                .zip
                .by_index(i)
                .map_err(|e| format!("not a readable FMU ({e})"))?;
            let raw = entry
                .name()
                .map_err(|e| format!("not a readable FMU ({e})"))?
                .to_string();
            if !(raw.starts_with(&binaries) || raw.starts_with("resources/")) {
                continue;
            }
            let Some(rel) = entry.enclosed_name() else {
                return Err(format!("entry `{raw}` points outside the FMU's folder"));
            };
            if entry.is_symlink() {
                return Err(format!(
                    "entry `{raw}` is a symbolic link (it may point outside the FMU's folder)"
                ));
            }
            let out: PathBuf = dir.join(rel);
            if entry.is_dir() {
                std::fs::create_dir_all(&out).map_err(|e| format!("unpacking `{raw}`: {e}"))?;
                continue;
            }
            if let Some(parent) = out.parent() {
                std::fs::create_dir_all(parent).map_err(|e| format!("unpacking `{raw}`: {e}"))?;
            }
            let mut file = File::create(&out).map_err(|e| format!("unpacking `{raw}`: {e}"))?;
            let n = std::io::copy(&mut (&mut entry).take(left + 1), &mut file)
                .map_err(|e| format!("unpacking `{raw}`: {e}"))?;
            if n > left {
                return Err(format!(
                    "unpacks to more than {} MiB (limit of one FMU)",
                    MAX_UNPACKED_BYTES >> 20
                ));
            }
            left -= n;
        }
        Ok(())
    }
}

/// Whether `head` (a file's first 20 bytes) is a shared-object header of this platform: ELF,
/// 64-bit little-endian, `ET_DYN`, x86-64 (or AArch64 on that machine). Other platforms are not
/// checked here (their loader reports).
fn shared_object_header(head: &[u8]) -> Result<(), String> {
    if !cfg!(target_os = "linux") {
        return Ok(());
    }
    if head.len() < 20 || &head[..4] != b"\x7fELF" {
        return Err("no ELF header".into());
    }
    if head[4] != 2 || head[5] != 1 {
        return Err("not a 64-bit little-endian ELF file".into());
    }
    let e_type = u16::from_le_bytes([head[16], head[17]]);
    if e_type != 3 {
        return Err(format!("ELF type {e_type}, not a shared object (3)"));
    }
    let machine = u16::from_le_bytes([head[18], head[19]]);
    let want = if cfg!(target_arch = "aarch64") {
        183
    } else {
        62
    };
    if machine != want {
        return Err(format!(
            "built for ELF machine {machine}, this is {} ({want})",
            std::env::consts::ARCH
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `modelDescription.xml` of 64 MiB + 1 byte (spaces, deflated to 64 kB) is
    /// refused naming the limit, having read at most the limit and one byte (on 8d33ade a 1 GiB
    /// description took 1.07 GB of memory); one of the limit's size is read.
    #[test]
    fn a_model_description_over_the_limit_is_refused_after_reading_the_limit() {
        use std::io::Write;
        let dir = tempfile::tempdir().unwrap();
        for (extra, refused) in [(1u64, true), (0, false)] {
            let path = dir.path().join(format!("big{extra}.fmu"));
            let mut z = zip::ZipWriter::new(File::create(&path).unwrap());
            let o = zip::write::SimpleFileOptions::default()
                .compression_method(zip::CompressionMethod::Deflated)
                .large_file(true);
            z.start_file("modelDescription.xml", o).unwrap();
            let block = vec![b' '; 1 << 20];
            for _ in 0..(MAX_DESCRIPTION_BYTES >> 20) {
                z.write_all(&block).unwrap();
            }
            z.write_all(&block[..extra as usize]).unwrap();
            z.finish().unwrap();
            let r = Archive::open(&path).unwrap().model_description();
            if refused {
                let e = r.unwrap_err();
                assert!(e.contains("larger than 64 MiB"), "{e}");
            } else {
                assert_eq!(r.unwrap().len() as u64, MAX_DESCRIPTION_BYTES);
            }
        }
    }

    /// The header check against this machine's own loadable libraries (its C library, found the
    /// way the loader would), and against what is not one.
    #[test]
    fn the_shared_object_header_of_this_platform_is_recognised() {
        let exe = std::fs::read(std::env::current_exe().unwrap()).unwrap();
        // The test binary is a position-independent executable: ELF type 3 too on Linux.
        if cfg!(target_os = "linux") {
            assert!(shared_object_header(&exe[..20]).is_ok());
            assert!(shared_object_header(b"not a shared library").is_err());
            let mut wrong = exe[..20].to_vec();
            wrong[18] = 40; // ARM
            assert!(
                shared_object_header(&wrong)
                    .unwrap_err()
                    .contains("machine 40")
            );
            let mut exec = exe[..20].to_vec();
            exec[16] = 2; // ET_EXEC
            assert!(
                shared_object_header(&exec)
                    .unwrap_err()
                    .contains("ELF type 2")
            );
        }
    }

    /// The platform folder follows the FMU's FMI version (`linux64` for 2.0, `x86_64-linux` for
    /// 3.0 on this machine), and unpacking takes only that folder and `resources/`: from an
    /// archive with binaries for both versions' folders, another platform and sources, an FMI 3.0
    /// run gets `binaries/x86_64-linux/` and `resources/`, an FMI 2.0 run `binaries/linux64/`.
    #[test]
    fn the_platform_folder_is_the_fmi_versions_and_only_it_is_unpacked() {
        use std::io::Write;
        if !(cfg!(target_os = "linux") && cfg!(target_arch = "x86_64")) {
            return;
        }
        assert_eq!(library_entry(FmiVersion::V2, "m"), "binaries/linux64/m.so");
        assert_eq!(
            library_entry(FmiVersion::V3, "m"),
            "binaries/x86_64-linux/m.so"
        );
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("both.fmu");
        let mut z = zip::ZipWriter::new(File::create(&path).unwrap());
        let o = zip::write::SimpleFileOptions::default();
        for name in [
            "modelDescription.xml",
            "binaries/linux64/m.so",
            "binaries/x86_64-linux/m.so",
            "binaries/x86_64-windows/m.dll",
            "resources/data.txt",
            "sources/m.c",
        ] {
            z.start_file(name, o).unwrap();
            z.write_all(name.as_bytes()).unwrap();
        }
        z.finish().unwrap();
        for (version, want) in [
            (
                FmiVersion::V3,
                ["binaries/x86_64-linux/m.so", "resources/data.txt"],
            ),
            (
                FmiVersion::V2,
                ["binaries/linux64/m.so", "resources/data.txt"],
            ),
        ] {
            let out = dir.path().join(format!("{version:?}"));
            Archive::open(&path)
                .unwrap()
                .unpack_runtime(&out, version)
                .unwrap();
            let mut got = Vec::new();
            let mut stack = vec![out.clone()];
            while let Some(d) = stack.pop() {
                for e in std::fs::read_dir(d).unwrap().flatten() {
                    if e.file_type().unwrap().is_dir() {
                        stack.push(e.path());
                    } else {
                        let rel = e.path().strip_prefix(&out).unwrap().to_path_buf();
                        got.push(rel.to_str().unwrap().to_string());
                    }
                }
            }
            got.sort();
            assert_eq!(got, want, "{version:?}");
            assert_eq!(
                std::fs::read_to_string(out.join(want[0])).unwrap(),
                want[0],
                "{version:?}"
            );
        }
    }
}
