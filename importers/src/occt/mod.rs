//! STEP (AP203/AP214/AP242) and IGES → [`Drawing`], through Open CASCADE 7.6 or later
//! (feature `occt`; the system's OCCT where there is one, else 7.8.1 built from source by
//! `occt-sys`, see `build.rs`; [`VERSION`] and [`ORIGIN`] say which).
//!
//! # Where OCCT runs
//!
//! [`crate::read`] follows [`ImportOptions::occt`](crate::ImportOptions::occt):
//! [`OcctRun::Worker`] runs the import in a child process ([`read_isolated`], the default of
//! the `qdconvert` command, which re-executes itself as `qdconvert __occt-worker FILE
//! OPTIONS_JSON` and calls [`worker_main`]); [`OcctRun::InProcess`] calls
//! [`read_in_process`]; [`OcctRun::Unset`] (the library default) refuses STEP and IGES
//! files, naming both choices. OCCT (7.8.1 at least) can crash on some inputs in a way no
//! handler survives (it segfaults on tessellated-only STEP files, for instance, although
//! this reader refuses those before OCCT's transfer reaches them): only the isolated read
//! guarantees that a crash becomes an [`ImportError`] for that file and that a batch goes
//! on. In process, every OCCT exception is still caught (the bridge turns
//! `Standard_Failure` and `std::exception` into errors, and `OSD::SetSignal` makes access
//! violations exceptions where OCCT can), reads are serialised by a lock (OCCT's readers
//! share global state) and run on a thread with a 256 MiB stack.
//!
//! # What is read
//!
//! 1. The file is read into an XCAF document (`STEPCAFControl_Reader`,
//!    `IGESCAFControl_Reader`) with names, colours and layers; coordinates are converted
//!    to millimetres ([`LengthUnit::Millimetre`](crate::LengthUnit); a STEP file without a
//!    length unit is [`LengthUnit::Unitless`](crate::LengthUnit)). Every root and every
//!    assembly component is placed with its location; a part's name (else its instance's)
//!    becomes [`Meta::name`](crate::Meta), its first layer [`Meta::layer`](crate::Meta),
//!    its colour [`Meta::color`](crate::Meta); named or coloured sub-shapes (faces) keep
//!    their own. [`Meta::kind`](crate::Meta) and `source_id` name the source entity
//!    (`ADVANCED_FACE` `#123`, `IGES 144` `D45`) where the transfer recorded it.
//! 2. Healing, with the file's own tolerance (STEP `UNCERTAINTY_MEASURE_WITH_UNIT`, IGES
//!    resolution; 1e-7 of the model size when it states none) unless
//!    [`ImportOptions::heal_tol`](crate::ImportOptions) (millimetres; 0 means OCCT's
//!    confusion distance, 1e-7 mm) is given: bodies
//!    with free edges are sewn (`BRepBuilderAPI_Sewing`), then everything goes through
//!    `ShapeFix_Shape` (which runs `ShapeFix_Wire` on every wire). Every repair is counted
//!    in the report (`repair: …: N` warnings). Face context is carried through both.
//! 3. The plane: [`PlaneChoice::Auto`] takes the plane with the largest total area of
//!    planar faces (surfaces of kind plane, or any other surface flat within tolerance,
//!    such as flat B-spline faces; ties go to the plane met first) and takes its faces;
//!    [`ImportOptions::faces`](crate::ImportOptions) takes faces by 0-based index (the
//!    order the healed model's faces are explored in) or by name, which must be planar
//!    and coplanar; [`PlaneChoice::Z`] and [`PlaneChoice::Plane`] cut the model's faces
//!    with that plane (`BRepAlgoAPI_Section`): the section edges become curves, and the
//!    faces lying in the plane become regions (the section repeats their boundary as
//!    curves of its own, which the healing builder merges as duplicates). A model of curves only (an IGES drawing)
//!    is read on the plane of its curves (`BRepBuilderAPI_FindPlane`). Edges that bound no
//!    face and lie in the chosen plane are added as curves in every case. The choice is
//!    the report's `plane (…)` warning, and [`Drawing::plane`](crate::Drawing) holds it.
//! 4. The 2D frame of the plane is canonical (see `frame`): a plane `z = c` keeps world X
//!    and Y. Each chosen face becomes a [`Region`](crate::Region) (even-odd; outer wire
//!    first, then the holes; edges in wire order from `BRepTools_WireExplorer`) whose
//!    loops index [`Drawing::curves`](crate::Drawing); an edge shared by two faces is one
//!    curve referenced twice. Curves are exact: lines, circles (→ arcs), ellipses (→
//!    elliptic arcs), B-splines (→ NURBS trimmed to the edge, periodic ones made
//!    non-periodic), with their parameter ranges; other kinds are converted to B-splines
//!    by OCCT (exactly where GeomConvert can, else within the edge tolerance, with a
//!    warning). Degenerated and seam edges are left out of loops.
//!
//! # Errors
//!
//! [`ImportError::Invalid`](crate::ImportError) names the file and the reason for: a
//! file OCCT cannot parse (with its first load messages), an IGES global section with an
//! invalid unit, a STEP file with tessellated geometry only, a model without faces or
//! curves, a model without planar faces when no plane is given, faces that do not exist,
//! are not planar or not coplanar, a plane that meets nothing, and (isolated) a crash or
//! time-out of the worker. Missing files are [`ImportError::Io`](crate::ImportError).

mod convert;
mod ffi;
mod frame;
mod iges_header;
mod worker;

pub use worker::{
    read_isolated, read_isolated_limited, read_isolated_timeout, worker_main, WorkerAnswer,
    WorkerError, WorkerOptions, WorkerPlane, DEFAULT_TIMEOUT, MAX_ANSWER,
};

use crate::{Drawing, Format, ImportError, ImportOptions, OcctRun, PlaneChoice};
use std::path::Path;
use std::sync::Mutex;

/// The version of the Open CASCADE this crate was built against ("7.6.3").
pub const VERSION: &str = env!("QDCONVERT_OCCT_VERSION");

/// Where that Open CASCADE came from: "system, <its CMake package file>", "built from
/// source by occt-sys" or "QDCONVERT_OCCT_DIR=<dir>".
pub const ORIGIN: &str = env!("QDCONVERT_OCCT_ORIGIN");

/// Stack of the thread an in-process read runs on (OCCT recurses deeply on some models).
const STACK: usize = 256 << 20;

/// The smallest healing tolerance, mm (OCCT's `Precision::Confusion()`).
const MIN_HEAL_TOL: f64 = 1e-7;

/// Serialises in-process reads: OCCT's readers share global state.
static OCCT_LOCK: Mutex<()> = Mutex::new(());

/// Reads a STEP or IGES file where `opts.occt` says (see the module docs).
pub fn read(path: &Path, opts: &ImportOptions) -> Result<Drawing, ImportError> {
    match &opts.occt {
        OcctRun::Unset => Err(ImportError::Unsupported {
            path: path.to_path_buf(),
            message: "STEP and IGES are read by Open CASCADE, and the caller has not chosen \
                      where it runs: set ImportOptions::occt to OcctRun::Worker (a child \
                      process, crash-safe; what the qdconvert command does) or \
                      OcctRun::InProcess"
                .into(),
        }),
        OcctRun::InProcess => read_in_process(path, opts),
        OcctRun::Worker {
            program,
            args,
            timeout,
        } => worker::read_with_worker(path, opts, program, args, *timeout),
    }
}

/// Reads a STEP or IGES file with Open CASCADE in this process (see the module docs for
/// what a crash inside OCCT means here). The format comes from the extension.
pub fn read_in_process(path: &Path, opts: &ImportOptions) -> Result<Drawing, ImportError> {
    let format = Format::from_path(path)?;
    let iges = match format {
        Format::Step => false,
        Format::Iges => true,
        other => {
            return Err(ImportError::Unsupported {
                path: path.to_path_buf(),
                message: format!("the Open CASCADE reader reads STEP and IGES, not {other:?}"),
            })
        }
    };
    crate::check_file(path, opts)?;
    validate(path, opts)?;
    if iges {
        check_iges_header(path)?;
    }
    let Some(path_str) = path.to_str() else {
        return Err(ImportError::invalid(
            path,
            None,
            "the path is not valid UTF-8, which Open CASCADE needs",
        ));
    };
    let params = ffi::ReadParams {
        path: path_str.to_string(),
        iges,
        // 0 asks for the tightest healing: OCCT's own confusion distance.
        heal_tol: opts.heal_tol.unwrap_or(0.0).max(MIN_HEAL_TOL),
        has_heal_tol: opts.heal_tol.is_some(),
    };
    let owned_path = path.to_path_buf();
    let owned_opts = opts.clone();
    let _guard = OCCT_LOCK.lock().unwrap_or_else(|p| p.into_inner());
    let job = std::thread::Builder::new()
        .name("occt-import".into())
        .stack_size(STACK)
        .spawn(move || {
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
                ffi::init_occt(false);
                let mut model = ffi::read_model(&params)
                    .map_err(|e| ImportError::invalid(&owned_path, None, e.what().to_string()))?;
                if model.is_null() {
                    return Err(ImportError::Internal {
                        path: owned_path.clone(),
                        reader: "STEP/IGES",
                        message: "the reader returned no model".into(),
                    });
                }
                convert::to_drawing(&owned_path, &mut model, &owned_opts)
            }))
        })
        .map_err(|e| ImportError::Internal {
            path: path.to_path_buf(),
            reader: "STEP/IGES",
            message: format!("cannot start the import thread: {e}"),
        })?;
    match job.join() {
        Ok(Ok(result)) => result,
        Ok(Err(panic)) | Err(panic) => Err(ImportError::Internal {
            path: path.to_path_buf(),
            reader: "STEP/IGES",
            message: format!("panic: {}", panic_text(&*panic)),
        }),
    }
}

/// Refuses an IGES file whose global section states no usable unit.
fn check_iges_header(path: &Path) -> Result<(), ImportError> {
    use std::io::Read;
    let io = |source| ImportError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut head = Vec::new();
    std::fs::File::open(path)
        .map_err(io)?
        .take(iges_header::HEAD_BYTES as u64)
        .read_to_end(&mut head)
        .map_err(io)?;
    iges_header::check_unit(&head).map_err(|m| ImportError::invalid(path, None, m))
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}

/// Checks the options a STEP/IGES read uses.
fn validate(path: &Path, opts: &ImportOptions) -> Result<(), ImportError> {
    if let Some(t) = opts.heal_tol {
        if !(t.is_finite() && t >= 0.0) {
            return Err(ImportError::invalid(
                path,
                None,
                format!("the healing tolerance {t} is not a length (finite, 0 or more)"),
            ));
        }
    }
    match opts.plane {
        PlaneChoice::Z(z) if !z.is_finite() => Err(ImportError::invalid(
            path,
            None,
            format!("the plane z = {z} is not finite"),
        )),
        PlaneChoice::Plane { origin, normal }
            if frame::Frame::of_plane(origin, normal).is_none() =>
        {
            Err(ImportError::invalid(
                path,
                None,
                format!(
                    "the plane through {origin:?} with normal {normal:?} is not a plane (zero or \
                     non-finite normal)"
                ),
            ))
        }
        _ => Ok(()),
    }
}
