//! Build script of `qdconvert-importers`: with the `occt` feature, finds (or builds) Open
//! CASCADE and compiles the project's C++ bridge to it (`cpp/occt_bridge.cxx`, bridged by
//! `src/occt/ffi.rs`). Without the feature it does nothing.
//!
//! Where OCCT comes from (`QDCONVERT_OCCT` chooses, unset means `auto`):
//! * `QDCONVERT_OCCT_DIR` set: the install there (`include/` or `include/opencascade/`, and
//!   `lib/` with the toolkits, static or shared), e.g. `$CARGO_TARGET_DIR/OCCT` of another
//!   target directory, so a second target directory does not build OCCT again;
//! * `system` (or `auto` when one is found): the system's OCCT 7.6 or later, found through
//!   its CMake package (`OpenCASCADEConfig.cmake` under `CMAKE_PREFIX_PATH`, `/usr/local`,
//!   `/usr`, `/opt`), as Debian's `libocct-*-dev` packages install it;
//! * `source` (or `auto` when none is found): `occt_sys::build_occt()` builds 7.8.1 from
//!   source with CMake into `$CARGO_TARGET_DIR/OCCT`, once for all profiles (the CMake flags
//!   do not depend on the profile); later builds only check that the install is up to date.
//!
//! The toolkits linked depend on the version (7.8 merged the STEP and IGES toolkits into
//! `TKDESTEP` and `TKDEIGES`); the bridge reads `OCC_VERSION_HEX` where the API moved. The
//! build prints which OCCT it uses, and hands it to the crate as `QDCONVERT_OCCT_VERSION`
//! and `QDCONVERT_OCCT_ORIGIN` (shown by `qdconvert --version`).

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    #[cfg(feature = "occt")]
    occt::build();
}

#[cfg(feature = "occt")]
mod occt {
    use std::path::{Path, PathBuf};

    /// The STEP and IGES reader toolkits from OCCT 7.8 on, which merged them.
    const READERS_78: &[&str] = &["TKDESTEP", "TKDEIGES"];

    /// The same before 7.8, split over more toolkits.
    const READERS_76: &[&str] = &[
        "TKXDESTEP",
        "TKSTEP",
        "TKSTEPAttr",
        "TKSTEP209",
        "TKSTEPBase",
        "TKXDEIGES",
        "TKIGES",
    ];

    /// The document framework the readers fill, on which they depend.
    const FRAMEWORK: &[&str] = &[
        "TKXCAF",
        "TKVCAF",
        "TKV3d",
        "TKService",
        "TKCAF",
        "TKLCAF",
        "TKCDF",
        "TKXSBase",
    ];

    /// The modelling toolkits under both.
    const MODELING: &[&str] = &[
        "TKBool",
        "TKBO",
        "TKPrim",
        "TKHLR",
        "TKMesh",
        "TKShHealing",
        "TKTopAlgo",
        "TKGeomAlgo",
        "TKBRep",
        "TKGeomBase",
        "TKG3d",
        "TKG2d",
        "TKMath",
        "TKernel",
    ];

    /// The C++ sources of the bridge.
    const SOURCES: &[&str] = &[
        "cpp/occt_bridge.cxx",
        "cpp/occt_bridge.hxx",
        "src/occt/ffi.rs",
    ];

    /// The oldest OCCT the bridge compiles against.
    const MIN: (u32, u32, u32) = (7, 6, 0);

    /// An OCCT install to build against.
    struct Install {
        /// The directory holding `Standard_Version.hxx`.
        include: PathBuf,
        /// The directory holding the toolkits.
        lib: PathBuf,
        /// Where it came from, for the build's message.
        origin: String,
    }

    pub fn build() {
        for var in ["QDCONVERT_OCCT", "QDCONVERT_OCCT_DIR", "CMAKE_PREFIX_PATH"] {
            println!("cargo:rerun-if-env-changed={var}");
        }
        let (install, version) = choose();
        let toolkits = toolkits(version, &install.lib);
        let kind = link_kind(&install.lib, &toolkits).unwrap_or_else(|e| panic!("{e}"));
        let v = format!("{}.{}.{}", version.0, version.1, version.2);
        println!(
            "cargo:warning=Open CASCADE {v} ({}, {} toolkits in {})",
            install.origin,
            if kind == "static" { "static" } else { "shared" },
            install.lib.display()
        );
        println!("cargo:rustc-env=QDCONVERT_OCCT_VERSION={v}");
        println!("cargo:rustc-env=QDCONVERT_OCCT_ORIGIN={}", install.origin);

        for s in SOURCES {
            println!("cargo:rerun-if-changed={s}");
        }
        cxx_build::bridge("src/occt/ffi.rs")
            .file("cpp/occt_bridge.cxx")
            .include(&install.include)
            .std("c++17")
            .define("_USE_MATH_DEFINES", None)
            // OCCT's headers are noisy under -Wall; the bridge's own warnings are fixed,
            // not hidden, when it is edited with warnings on.
            .warnings(false)
            .compile("qdconvert_occt_bridge");

        println!("cargo:rustc-link-search=native={}", install.lib.display());
        for tk in &toolkits {
            if kind == "static" {
                // Not bundled into the rlib (hundreds of MB): passed to the final link, in
                // order.
                println!("cargo:rustc-link-lib=static:-bundle={tk}");
            } else {
                println!("cargo:rustc-link-lib=dylib={tk}");
            }
        }
        for sys in ["pthread", "dl", "m"] {
            println!("cargo:rustc-link-lib=dylib={sys}");
        }
    }

    /// The install `QDCONVERT_OCCT` and `QDCONVERT_OCCT_DIR` ask for, with its version.
    fn choose() -> (Install, (u32, u32, u32)) {
        let versioned = |i: Install| {
            let v = read_version(&i.include).unwrap_or_else(|e| panic!("{e}"));
            (i, v)
        };
        let too_old = |i: &Install, v: (u32, u32, u32)| {
            format!(
                "Open CASCADE {}.{}.{} at {} is older than 7.6, the oldest the bridge supports",
                v.0,
                v.1,
                v.2,
                i.include.display()
            )
        };
        if let Some(dir) = std::env::var_os("QDCONVERT_OCCT_DIR") {
            let root = PathBuf::from(dir);
            let (i, v) = versioned(Install {
                include: include_dir(&root.join("include")).unwrap_or_else(|| {
                    panic!(
                        "Open CASCADE headers (Standard_Version.hxx) not found under {} \
                         (QDCONVERT_OCCT_DIR must be a finished OCCT install)",
                        root.join("include").display()
                    )
                }),
                lib: root.join("lib"),
                origin: format!("QDCONVERT_OCCT_DIR={}", root.display()),
            });
            if v < MIN {
                panic!("{}", too_old(&i, v));
            }
            return (i, v);
        }
        let mode = std::env::var("QDCONVERT_OCCT").unwrap_or_default();
        match mode.as_str() {
            "" | "auto" => match system().map(versioned) {
                Some((i, v)) => {
                    let problem = if v < MIN {
                        Err(too_old(&i, v))
                    } else {
                        link_kind(&i.lib, &toolkits(v, &i.lib)).map(|_| ())
                    };
                    match problem {
                        Ok(()) => (i, v),
                        Err(e) => {
                            println!("cargo:warning={e}: building 7.8.1 from source instead");
                            versioned(source())
                        }
                    }
                }
                None => versioned(source()),
            },
            "system" => {
                let (i, v) = versioned(system().unwrap_or_else(|| {
                    panic!(
                        "QDCONVERT_OCCT=system, but no OpenCASCADEConfig.cmake was found under \
                         CMAKE_PREFIX_PATH, /usr/local, /usr or /opt (on Debian and Ubuntu: \
                         scripts/setup-build-deps.sh installs libocct-*-dev)"
                    )
                }));
                if v < MIN {
                    panic!("{} (QDCONVERT_OCCT=source builds 7.8.1)", too_old(&i, v));
                }
                (i, v)
            }
            "source" => versioned(source()),
            other => panic!(
                "QDCONVERT_OCCT={other:?}: expected auto, system or source (or set \
                 QDCONVERT_OCCT_DIR to an install)"
            ),
        }
    }

    /// Open CASCADE 7.8.1 built from source by `occt-sys` (once per target directory).
    fn source() -> Install {
        occt_sys::build_occt();
        let root = occt_sys::occt_path();
        // occt-sys names it through the build directory (`out/../../../../OCCT`).
        let root = std::fs::canonicalize(&root).unwrap_or(root);
        Install {
            include: include_dir(&root.join("include")).unwrap_or_else(|| root.join("include")),
            lib: root.join("lib"),
            origin: "built from source by occt-sys".to_string(),
        }
    }

    /// The system's OCCT, from the first `OpenCASCADEConfig.cmake` found whose headers and
    /// libraries exist.
    fn system() -> Option<Install> {
        let mut prefixes: Vec<PathBuf> = std::env::var_os("CMAKE_PREFIX_PATH")
            .map(|v| std::env::split_paths(&v).collect())
            .unwrap_or_default();
        prefixes.extend(["/usr/local", "/usr"].map(PathBuf::from));
        if let Ok(rd) = std::fs::read_dir("/opt") {
            let mut opt: Vec<PathBuf> = rd.flatten().map(|e| e.path()).collect();
            opt.sort();
            prefixes.extend(opt);
        }
        for prefix in prefixes {
            for config in configs_under(&prefix) {
                if let Some(found) = from_config(&config) {
                    return Some(found);
                }
            }
        }
        None
    }

    /// The CMake package files of OCCT under one prefix, in the places CMake's
    /// `find_package` looks (`lib/cmake/opencascade*`, `lib/<triplet>/cmake/opencascade*`,
    /// `share/cmake/opencascade*`, `cmake/`).
    fn configs_under(prefix: &Path) -> Vec<PathBuf> {
        let mut dirs = vec![prefix.join("cmake")];
        for base in [
            prefix.join("lib"),
            prefix.join("lib64"),
            prefix.join("share"),
        ] {
            let mut bases = vec![base.join("cmake")];
            if let Ok(rd) = std::fs::read_dir(&base) {
                let mut sub: Vec<PathBuf> = rd.flatten().map(|e| e.path().join("cmake")).collect();
                sub.sort();
                bases.extend(sub);
            }
            for b in bases {
                if let Ok(rd) = std::fs::read_dir(&b) {
                    let mut sub: Vec<PathBuf> = rd
                        .flatten()
                        .map(|e| e.path())
                        .filter(|p| {
                            p.file_name()
                                .and_then(|n| n.to_str())
                                .is_some_and(|n| n.to_ascii_lowercase().starts_with("opencascade"))
                        })
                        .collect();
                    sub.sort();
                    dirs.extend(sub);
                }
            }
        }
        dirs.into_iter()
            .map(|d| d.join("OpenCASCADEConfig.cmake"))
            .filter(|f| f.is_file())
            .collect()
    }

    /// The install a CMake package file describes (its `OpenCASCADE_INCLUDE_DIR` and
    /// `OpenCASCADE_LIBRARY_DIR`, absolute or relative to the install prefix the file
    /// derives from its own place), if both directories exist.
    fn from_config(config: &Path) -> Option<Install> {
        let text = std::fs::read_to_string(config).ok()?;
        // The prefix as the file computes it: its directory's parent, less a trailing
        // `cmake`, then a trailing `lib` (Debian's multi-arch file states absolute paths).
        let mut prefix = config.parent()?.parent()?.to_path_buf();
        for tail in ["cmake", "lib"] {
            if prefix.file_name().is_some_and(|n| n == tail) {
                prefix = prefix.parent()?.to_path_buf();
            }
        }
        let var = |name: &str| -> Option<PathBuf> {
            let key = format!("set ({name}");
            let alt = format!("set({name}");
            let line = text
                .lines()
                .map(str::trim)
                .find(|l| l.starts_with(&key) || l.starts_with(&alt))?;
            let value = line.split('"').nth(1)?;
            let value = value.replace("${OpenCASCADE_INSTALL_PREFIX}", &prefix.to_string_lossy());
            let p = PathBuf::from(value);
            Some(if p.is_absolute() { p } else { prefix.join(p) })
        };
        let include = include_dir(&var("OpenCASCADE_INCLUDE_DIR")?)?;
        let lib = var("OpenCASCADE_LIBRARY_DIR")?;
        lib.is_dir().then(|| Install {
            include,
            lib,
            origin: format!("system, {}", config.display()),
        })
    }

    /// The toolkits the bridge needs from an OCCT version in `lib`, each before the
    /// toolkits it depends on (the order a single-pass linker needs for static libraries).
    /// `TKDE`, the data-exchange wrapper the 7.8 readers depend on (7.7 has it too, 7.6 does
    /// not), goes between the framework and the modelling toolkits.
    fn toolkits(version: (u32, u32, u32), lib: &Path) -> Vec<&'static str> {
        let mut all = if version >= (7, 8, 0) {
            READERS_78
        } else {
            READERS_76
        }
        .to_vec();
        all.extend_from_slice(FRAMEWORK);
        let has_de = ["a", "so", "dylib"]
            .iter()
            .any(|ext| lib.join(format!("libTKDE.{ext}")).is_file());
        if version >= (7, 8, 0) || has_de {
            all.push("TKDE");
        }
        all.extend_from_slice(MODELING);
        all
    }

    /// `dir` or `dir/opencascade`, whichever holds `Standard_Version.hxx`.
    fn include_dir(dir: &Path) -> Option<PathBuf> {
        [dir.to_path_buf(), dir.join("opencascade")]
            .into_iter()
            .find(|d| d.join("Standard_Version.hxx").is_file())
    }

    /// The version `Standard_Version.hxx` states.
    fn read_version(include: &Path) -> Result<(u32, u32, u32), String> {
        let file = include.join("Standard_Version.hxx");
        let text = std::fs::read_to_string(&file)
            .map_err(|e| format!("cannot read {}: {e}", file.display()))?;
        let get = |name: &str| -> Result<u32, String> {
            text.lines()
                .filter_map(|l| l.trim().strip_prefix("#define "))
                .filter_map(|l| l.trim().strip_prefix(name))
                .find_map(|rest| rest.trim().parse::<u32>().ok())
                .ok_or_else(|| format!("{} does not define {name}", file.display()))
        };
        Ok((
            get("OCC_VERSION_MAJOR")?,
            get("OCC_VERSION_MINOR")?,
            get("OCC_VERSION_MAINTENANCE")?,
        ))
    }

    /// `static` where every toolkit is there as `lib<tk>.a`, else `dylib` where every one
    /// is there as `lib<tk>.so` (or `.dylib`); an error naming the missing ones otherwise.
    fn link_kind(lib: &Path, toolkits: &[&str]) -> Result<&'static str, String> {
        let missing = |ext: &str| -> Vec<&str> {
            toolkits
                .iter()
                .copied()
                .filter(|tk| !lib.join(format!("lib{tk}.{ext}")).is_file())
                .collect()
        };
        let statics = missing("a");
        if statics.is_empty() {
            return Ok("static");
        }
        let shared = missing(if cfg!(target_os = "macos") {
            "dylib"
        } else {
            "so"
        });
        if shared.is_empty() {
            return Ok("dylib");
        }
        Err(format!(
            "Open CASCADE at {} lacks the toolkits {} (an unfinished build, or a \
             distribution package missing: libocct-data-exchange-dev, libocct-ocaf-dev, \
             libocct-visualization-dev, libocct-modeling-algorithms-dev)",
            lib.display(),
            shared.join(", ")
        ))
    }
}
