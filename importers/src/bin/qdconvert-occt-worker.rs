//! The Open CASCADE import worker as a program of its own: `qdconvert-occt-worker FILE
//! OPTIONS_JSON`, the protocol of `qdconvert_importers::occt::read_isolated`. The
//! `qdconvert` command does the same as `qdconvert __occt-worker FILE OPTIONS_JSON`; this
//! one serves the importers' own tests and callers of the library.

fn main() {
    std::process::exit(qdconvert_importers::occt::worker_main(
        std::env::args_os().skip(1),
    ));
}
