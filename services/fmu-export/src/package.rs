//! The packager: [`export`] writes one `.fmu` — `modelDescription.xml`, the binary under
//! `binaries/<platform>/<modelIdentifier>.so`, `resources/skyloop-fmu.ron` and
//! `documentation/index.html` — after checking the configurations by their own rules and
//! against each other. The archive is written to a temporary file beside `out`, synced and
//! renamed over it: `out` is the old file or the whole new one, never half of one, and a
//! failure leaves no temporary file behind. Entries carry a fixed date (1980-01-01), so
//! the same request gives the same bytes.

use crate::baked::{BakedConfig, RESOURCE_FILE};
use crate::documentation::{index_html, summary};
use crate::error::ExportError;
use crate::fmi_version::FmiVersion;
use crate::kind::ExportKind;
use crate::model_description::{model_description_xml, FmuDescription};
use crate::variables::{VariableCounts, DEFAULT_SCENARIO};
use skyloop_model::checks::check_scenario;
use skyloop_model::sensors::Sensors;
use skyloop_model::VehicleModel;
use skyloop_shared_types::config::cross::check_sensor_noise;
use skyloop_shared_types::config::{embedded, Loaded, SensorConfig, VehicleConfig};
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

/// What to export.
#[derive(Debug, Clone)]
pub struct ExportRequest {
    /// The plant or a law.
    pub kind: ExportKind,
    /// FMI 2.0 or 3.0.
    pub fmi: FmiVersion,
    /// The vehicle (baked into the FMU).
    pub vehicle: VehicleConfig,
    /// The sensors (baked into the FMU; the plant samples them, a law ignores them).
    pub sensors: SensorConfig,
    /// The built `skyloop-fmu-binary` cdylib, `target/<profile>/libskyloop_fmu.so`.
    pub binary: PathBuf,
    /// The `.fmu` to write (replaced if it exists; its directory must exist).
    pub out: PathBuf,
}

/// What [`export`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportReport {
    /// The `.fmu` written.
    pub path: PathBuf,
    /// Its size, bytes.
    pub bytes: u64,
    /// The modelIdentifier (the binary's name in the archive).
    pub model_identifier: String,
    /// The FMI version.
    pub fmi: FmiVersion,
    /// The guid / instantiationToken.
    pub token: String,
    /// The variables of the description.
    pub variables: VariableCounts,
    /// The archive's files, in order.
    pub files: Vec<String>,
}

/// Writes the FMU of `request` (see the module documentation).
pub fn export(request: &ExportRequest) -> Result<ExportReport, ExportError> {
    let baked = BakedConfig::new(
        request.kind,
        request.fmi,
        &request.vehicle,
        &request.sensors,
    )?;
    check_together(&request.vehicle, &request.sensors)?;
    let variables = baked.variables();
    let tick_s = request.vehicle.tick_period_s;
    let model_identifier = baked.model_identifier.clone();
    let stop_time_s = match request.kind {
        ExportKind::Plant => Some(
            embedded::scenario(DEFAULT_SCENARIO)
                .expect("the embedded scenarios are valid (tested)")
                .duration_s,
        ),
        ExportKind::Law(_) => None,
    };
    let description = summary(request.kind, tick_s);
    let xml = model_description_xml(&FmuDescription {
        fmi: request.fmi,
        model_name: &request.kind.model_name(),
        model_identifier: &model_identifier,
        description: &description,
        token: &baked.token,
        tick_s,
        stop_time_s,
        can_serialize_state: matches!(request.kind, ExportKind::Law(_)),
        variables: &variables,
    });
    let html = index_html(
        request.kind,
        request.fmi,
        &model_identifier,
        tick_s,
        &variables,
    );
    let binary = read_shared_library(&request.binary)?;
    let so_path = format!("{}/{model_identifier}.so", request.fmi.binary_dir());
    let resource_path = format!("resources/{RESOURCE_FILE}");
    let entries: [(&str, Vec<u8>, u32); 4] = [
        ("modelDescription.xml", xml.into_bytes(), 0o644),
        (&so_path, binary, 0o755),
        (&resource_path, baked.to_ron()?.into_bytes(), 0o644),
        ("documentation/index.html", html.into_bytes(), 0o644),
    ];
    let directories = [
        "binaries/".to_string(),
        format!("{}/", request.fmi.binary_dir()),
        "resources/".to_string(),
        "documentation/".to_string(),
    ];
    write_atomically(&request.out, |file| {
        write_archive(file, &directories, &entries)
    })?;
    let bytes = std::fs::metadata(&request.out)
        .map_err(|source| ExportError::Write {
            path: request.out.clone(),
            source,
        })?
        .len();
    Ok(ExportReport {
        path: request.out.clone(),
        bytes,
        model_identifier,
        fmi: request.fmi,
        token: baked.token.clone(),
        variables: variables.counts(request.fmi),
        files: entries.iter().map(|(n, _, _)| n.to_string()).collect(),
    })
}

/// The rules that span the configurations: the sensors can be built on the vehicle and
/// their noise fits its tick, and the default scenario's road fits the vehicle.
fn check_together(vehicle: &VehicleConfig, sensors: &SensorConfig) -> Result<(), ExportError> {
    let model = VehicleModel::new(vehicle)?;
    Sensors::new(sensors, &model).map_err(ExportError::Sensors)?;
    let text =
        ron::ser::to_string_pretty(sensors, ron::ser::PrettyConfig::default()).map_err(|e| {
            ExportError::Serialize {
                what: "sensor configuration",
                reason: e.to_string(),
            }
        })?;
    let loaded = Loaded::new(sensors.clone(), "sensor configuration", text);
    check_sensor_noise(&loaded, vehicle.tick_period_s).map_err(|source| ExportError::Config {
        what: "sensor configuration",
        source: Box::new(source),
    })?;
    let scenario = embedded::scenario_loaded(DEFAULT_SCENARIO)
        .expect("the embedded scenarios are valid (tested)");
    check_scenario(&model, &scenario, None).map_err(|source| ExportError::Config {
        what: "vehicle configuration (with the default scenario `bump`)",
        source: Box::new(source),
    })
}

/// The binary's bytes, checked to be an ELF shared object.
fn read_shared_library(path: &Path) -> Result<Vec<u8>, ExportError> {
    let bytes = std::fs::read(path).map_err(|source| ExportError::ReadBinary {
        path: path.to_path_buf(),
        source,
    })?;
    // ELF magic, and e_type (offset 16, little-endian on x86-64) ET_DYN = 3.
    let is_shared = bytes.len() > 18 && bytes[..4] == *b"\x7fELF" && bytes[16..18] == [3, 0];
    if is_shared {
        Ok(bytes)
    } else {
        Err(ExportError::NotSharedLibrary {
            path: path.to_path_buf(),
        })
    }
}

fn write_archive(
    file: File,
    directories: &[String],
    entries: &[(&str, Vec<u8>, u32)],
) -> Result<File, zip::result::ZipError> {
    let mut zip = ZipWriter::new(file);
    let options = |mode: u32| {
        SimpleFileOptions::default()
            .compression_method(CompressionMethod::Deflated)
            .last_modified_time(DateTime::default())
            .unix_permissions(mode)
    };
    for dir in directories {
        zip.add_directory(dir.as_str(), options(0o755))?;
    }
    for (name, bytes, mode) in entries {
        zip.start_file(*name, options(*mode))?;
        zip.write_all(bytes)?;
    }
    zip.finish()
}

/// Lets `write` fill a fresh temporary file beside `path`, syncs it and renames it over
/// `path`; on any error the temporary file is removed.
fn write_atomically(
    path: &Path,
    write: impl FnOnce(File) -> Result<File, zip::result::ZipError>,
) -> Result<(), ExportError> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let io = |source: std::io::Error| ExportError::Write {
        path: path.to_path_buf(),
        source,
    };
    let name = path.file_name().ok_or_else(|| {
        io(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "the path has no file name",
        ))
    })?;
    let tmp = path.with_file_name(format!(
        ".{}.tmp-{}-{}",
        name.to_string_lossy(),
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .map_err(io)?;
    let result = write(file)
        .map_err(|source| ExportError::Zip {
            path: path.to_path_buf(),
            source,
        })
        .and_then(|file| file.sync_all().map_err(io))
        .and_then(|()| std::fs::rename(&tmp, path).map_err(io));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
        return result;
    }
    // The rename is durable once the directory is synced.
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        let _ = File::open(dir).and_then(|d| d.sync_all());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_model::LawKind;
    use std::io::Read;

    /// A scratch directory removed on drop.
    struct Scratch(PathBuf);
    impl Scratch {
        fn new(tag: &str) -> Self {
            let p = std::env::temp_dir()
                .join(format!("skyloop-fmu-package-{tag}-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&p);
            std::fs::create_dir_all(&p).unwrap();
            Self(p)
        }
    }
    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    /// A stand-in shared object: the ELF header's first 18 bytes are all the packager reads.
    fn fake_so(dir: &Path) -> PathBuf {
        let mut bytes = b"\x7fELF\x02\x01\x01\0\0\0\0\0\0\0\0\0\x03\0".to_vec();
        bytes.extend_from_slice(&[0u8; 64]);
        let p = dir.join("libfake.so");
        std::fs::write(&p, bytes).unwrap();
        p
    }

    fn request(dir: &Path, kind: ExportKind, fmi: FmiVersion) -> ExportRequest {
        ExportRequest {
            kind,
            fmi,
            vehicle: embedded::vehicle(),
            sensors: embedded::sensors_or_file(None).unwrap(),
            binary: fake_so(dir),
            out: dir.join("out.fmu"),
        }
    }

    fn names_in(path: &Path) -> Vec<String> {
        let mut z = zip::ZipArchive::new(File::open(path).unwrap()).unwrap();
        (0..z.len())
            .map(|i| z.by_index(i).unwrap().name().to_string())
            .collect()
    }

    #[test]
    fn the_archive_has_the_standard_layout_for_each_version() {
        let s = Scratch::new("layout");
        let r = export(&request(&s.0, ExportKind::Plant, FmiVersion::V2)).unwrap();
        assert_eq!(r.model_identifier, "skyloop_2s1");
        let names = names_in(&r.path);
        for f in [
            "modelDescription.xml",
            "binaries/linux64/skyloop_2s1.so",
            "resources/skyloop-fmu.ron",
            "documentation/index.html",
        ] {
            assert!(names.contains(&f.to_string()), "{f} in {names:?}");
        }
        assert_eq!(r.bytes, std::fs::metadata(&r.path).unwrap().len());
        let law = ExportKind::Law(LawKind::SkyhookNonlinear);
        let r = export(&request(&s.0, law, FmiVersion::V3)).unwrap();
        assert!(names_in(&r.path)
            .contains(&"binaries/x86_64-linux/skyloop_law_skyhook_nonlinear.so".to_string()));
        assert_eq!((r.variables.inputs, r.variables.outputs), (35, 4));
    }

    #[test]
    fn the_same_request_gives_the_same_bytes() {
        let s = Scratch::new("determinism");
        let req = request(&s.0, ExportKind::Plant, FmiVersion::V3);
        export(&req).unwrap();
        let first = std::fs::read(&req.out).unwrap();
        export(&req).unwrap();
        assert_eq!(first, std::fs::read(&req.out).unwrap());
    }

    #[test]
    fn the_baked_file_reads_back_with_the_descriptions_token() {
        let s = Scratch::new("baked");
        let r = export(&request(&s.0, ExportKind::Plant, FmiVersion::V2)).unwrap();
        let mut z = zip::ZipArchive::new(File::open(&r.path).unwrap()).unwrap();
        let mut text = String::new();
        z.by_name("resources/skyloop-fmu.ron")
            .unwrap()
            .read_to_string(&mut text)
            .unwrap();
        let baked = BakedConfig::from_ron(&text, "skyloop-fmu.ron").unwrap();
        assert_eq!(baked.token, r.token);
        let mut xml = String::new();
        z.by_name("modelDescription.xml")
            .unwrap()
            .read_to_string(&mut xml)
            .unwrap();
        assert!(xml.contains(&format!("guid=\"{}\"", r.token)));
    }

    #[test]
    fn a_missing_or_foreign_binary_is_refused_and_nothing_is_written() {
        let s = Scratch::new("refusals");
        let mut req = request(&s.0, ExportKind::Plant, FmiVersion::V2);
        req.binary = s.0.join("absent.so");
        let e = export(&req).unwrap_err().to_string();
        assert!(e.contains("absent.so"), "{e}");
        std::fs::write(s.0.join("text.so"), b"not a library").unwrap();
        req.binary = s.0.join("text.so");
        let e = export(&req).unwrap_err().to_string();
        assert!(e.contains("is not an ELF shared library"), "{e}");
        req.binary = fake_so(&s.0);
        req.out = s.0.join("no-such-dir/out.fmu");
        let e = export(&req).unwrap_err().to_string();
        assert!(e.contains("no-such-dir/out.fmu"), "{e}");
        let left: Vec<_> = std::fs::read_dir(&s.0)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .filter(|n| n.contains(".tmp-") || n.ends_with(".fmu"))
            .collect();
        assert!(left.is_empty(), "{left:?}");
    }

    #[test]
    fn a_vehicle_that_breaks_a_rule_is_refused_naming_the_field() {
        let s = Scratch::new("vehicle");
        let mut req = request(&s.0, ExportKind::Plant, FmiVersion::V3);
        req.vehicle.control.initial_current_a = f64::NAN;
        let e = export(&req).unwrap_err().to_string();
        assert!(e.contains("control.initial_current_a"), "{e}");
        assert!(!req.out.exists());
    }
}
