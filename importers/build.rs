//! Build script of `qdconvert-importers`: with the `occt` feature, builds (or finds) Open
//! CASCADE 7.8.1 and compiles the project's C++ bridge to it (`cpp/occt_bridge.cxx`,
//! bridged by `src/occt/ffi.rs`). Without the feature it does nothing.
//!
//! Where OCCT comes from:
//! * `QDCONVERT_OCCT_DIR` set: a finished OCCT 7.8 install there (`include/` and `lib/` with
//!   the static toolkits, e.g. `$CARGO_TARGET_DIR/OCCT` of another target directory), so a
//!   second target directory does not build OCCT again;
//! * otherwise `occt_sys::build_occt()` builds it from source with CMake into
//!   `$CARGO_TARGET_DIR/OCCT`, once for all profiles (the CMake flags do not depend on the
//!   profile); later builds only check that the install is up to date.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    #[cfg(feature = "occt")]
    occt::build();
}

#[cfg(feature = "occt")]
mod occt {
    use std::path::{Path, PathBuf};

    /// The static toolkits the bridge needs, each before the toolkits it depends on (the
    /// order a single-pass linker needs).
    const TOOLKITS: &[&str] = &[
        "TKDESTEP",
        "TKDEIGES",
        "TKXCAF",
        "TKVCAF",
        "TKV3d",
        "TKService",
        "TKCAF",
        "TKLCAF",
        "TKCDF",
        "TKXSBase",
        "TKDE",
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

    pub fn build() {
        println!("cargo:rerun-if-env-changed=QDCONVERT_OCCT_DIR");
        let root = match std::env::var_os("QDCONVERT_OCCT_DIR") {
            Some(dir) => PathBuf::from(dir),
            None => {
                occt_sys::build_occt();
                occt_sys::occt_path()
            }
        };
        let include = root.join("include");
        let lib = root.join("lib");
        for (what, dir) in [("headers", &include), ("libraries", &lib)] {
            if !dir.is_dir() {
                panic!(
                    "Open CASCADE {what} not found at {} (set QDCONVERT_OCCT_DIR to a finished \
                     OCCT 7.8 install, or unset it to build OCCT from source)",
                    dir.display()
                );
            }
        }
        check_toolkits(&lib);

        for s in SOURCES {
            println!("cargo:rerun-if-changed={s}");
        }
        cxx_build::bridge("src/occt/ffi.rs")
            .file("cpp/occt_bridge.cxx")
            .include(&include)
            .std("c++17")
            .define("_USE_MATH_DEFINES", None)
            // OCCT's headers are noisy under -Wall; the bridge's own warnings are fixed,
            // not hidden, when it is edited with warnings on.
            .warnings(false)
            .compile("qdconvert_occt_bridge");

        println!("cargo:rustc-link-search=native={}", lib.display());
        for tk in TOOLKITS {
            // Not bundled into the rlib (hundreds of MB): passed to the final link, in order.
            println!("cargo:rustc-link-lib=static:-bundle={tk}");
        }
        for sys in ["pthread", "dl", "m"] {
            println!("cargo:rustc-link-lib=dylib={sys}");
        }
    }

    fn check_toolkits(lib: &Path) {
        let missing: Vec<&str> = TOOLKITS
            .iter()
            .copied()
            .filter(|tk| !lib.join(format!("lib{tk}.a")).is_file())
            .collect();
        if !missing.is_empty() {
            panic!(
                "Open CASCADE at {} lacks the static toolkits {} (an unfinished or shared build?)",
                lib.display(),
                missing.join(", ")
            );
        }
    }
}
