//! Clockwise hatch arc edges in DWG. DXF stores a clockwise edge's angles as 360° minus
//! each; whether DWG stores those or the true angles is not settled by any corpus file
//! (LibreDWG copies DWG values to DXF unchanged, acadrust's DWG writer writes true angles).
//! The reader takes the stored reading first and falls back to the other where only that
//! one joins the neighbouring edges. Both conventions are written here, through acadrust's
//! DWG writer, from the corpus DXF with 17 arc edges (4 clockwise), and must read back as the
//! DXF does.

mod dxf_support;

use acadrust::entities::BoundaryEdge;
use acadrust::{DwgWriter, DxfReader, EntityType};
use dxf_support::*;
use std::f64::consts::TAU;
use std::path::PathBuf;

fn write_dwg(name: &str, mirror_clockwise: bool) -> PathBuf {
    let src = corpus("dxf").join("ezdxf_clockwise_arcs_hatch.dxf");
    let mut doc = DxfReader::from_file(&src).unwrap().read().unwrap();
    let mut flipped = 0;
    if mirror_clockwise {
        for e in doc.entities_mut() {
            if let EntityType::Hatch(h) = e {
                for p in &mut h.paths {
                    for edge in &mut p.edges {
                        if let BoundaryEdge::CircularArc(a) = edge {
                            if !a.counter_clockwise {
                                a.start_angle = TAU - a.start_angle;
                                a.end_angle = TAU - a.end_angle;
                                flipped += 1;
                            }
                        }
                    }
                }
            }
        }
        assert_eq!(flipped, 4, "clockwise arc edges in the sample");
    }
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("dwg_hatch");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    DwgWriter::write_to_file(&path, &doc).unwrap();
    path
}

#[test]
fn clockwise_hatch_arcs_read_the_same_from_dwg_in_either_convention() {
    let dxf = read(&corpus("dxf").join("ezdxf_clockwise_arcs_hatch.dxf")).unwrap();
    for (name, mirror) in [("true_angles.dwg", false), ("stored_angles.dwg", true)] {
        let dwg = read(&write_dwg(name, mirror)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(dwg.regions.len(), 1, "{name}");
        let ext = dwg.bbox().diagonal();
        for l in &dwg.regions[0].loops {
            assert!(
                loop_gap(&dwg, l) < 1e-9 * ext,
                "{name}: a loop does not close"
            );
        }
        let left = unmatched(&dwg, &dxf, 1e-9 * ext);
        assert!(
            left.is_empty(),
            "{name}: curves unlike the DXF's: {left:#?}"
        );
        assert_eq!(dwg.curves.len(), dxf.curves.len());
    }
}
