//! `qdconvert inspect`: what a file holds, what healing does to it, and the size of the
//! mesh the given options would make.

use super::args::InspectArgs;
use super::{options, read_input};
use anyhow::Result;
use qdconvert::pipeline;
use serde::Serialize;
use std::collections::BTreeMap;

#[derive(Serialize)]
struct FaceInfo {
    id: usize,
    layer: Option<String>,
    name: Option<String>,
    holes: usize,
    edges: usize,
    embedded_edges: usize,
    area: f64,
    removed: bool,
}

#[derive(Serialize)]
struct Inspection {
    file: String,
    unit: String,
    extent: [f64; 4],
    plane: Option<qdconvert_importers::Plane3>,
    read: BTreeMap<String, usize>,
    skipped: BTreeMap<String, usize>,
    layers: BTreeMap<String, usize>,
    regions: usize,
    warnings: Vec<String>,
    heal_summary: String,
    heal: serde_json::Value,
    vertices: usize,
    edges: usize,
    faces: Vec<FaceInfo>,
    attr_warnings: Vec<String>,
    /// `None` when the partition fails (`prediction_error` says why).
    prediction: Option<qdconvert::engine::Prediction>,
    prediction_error: Option<String>,
}

pub fn run(a: &InspectArgs) -> Result<()> {
    let opts = options(&a.model, None)?;
    let (drawing, t_import) = read_input(&a.input, &opts)?;
    let mut layers = BTreeMap::new();
    for e in &drawing.curves {
        *layers
            .entry(e.meta.layer.clone().unwrap_or_else(|| "(none)".into()))
            .or_insert(0usize) += 1;
    }
    let bb = drawing.bbox();
    let p = pipeline::prepare(drawing, &opts, t_import)?;
    let m = &p.model;
    let faces: Vec<FaceInfo> = m
        .faces
        .iter()
        .enumerate()
        .map(|(i, f)| FaceInfo {
            id: i,
            layer: f.origin.layer.clone(),
            name: f.origin.name.clone(),
            holes: f.holes.len(),
            edges: f.outer.uses.len() + f.holes.iter().map(|h| h.uses.len()).sum::<usize>(),
            embedded_edges: f.embedded_edges.len(),
            area: p
                .frame
                .area_to_drawing(m.face_area(qdconvert::model::FaceId(i as u32))),
            removed: f.attrs.remove,
        })
        .collect();
    // a model that heals but cannot be partitioned is still worth describing
    let (prediction, prediction_error) =
        match qdconvert::engine::predict(m, &p.frame.mesh_options(&opts.mesh)) {
            Ok(p) => (Some(p), None),
            Err(e) => (None, Some(format!("{e}{}", p.frame.note()))),
        };
    let ins = Inspection {
        file: a.input.display().to_string(),
        unit: match p.drawing.unit {
            qdconvert_importers::LengthUnit::Millimetre => "mm".into(),
            qdconvert_importers::LengthUnit::Unitless => "(none stated)".into(),
        },
        extent: [bb.min.x, bb.min.y, bb.max.x, bb.max.y],
        plane: p.drawing.plane,
        read: p.drawing.report.read.clone(),
        skipped: p.drawing.report.skipped.clone(),
        layers,
        regions: p.drawing.regions.len(),
        warnings: p.drawing.report.warnings.clone(),
        heal_summary: p.heal_report.summary(),
        heal: serde_json::to_value(&p.heal_report.counts)?,
        vertices: m.vertices.len(),
        edges: m.edges.len(),
        faces,
        attr_warnings: p.attr_warnings.clone(),
        prediction,
        prediction_error,
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&ins)?);
        return Ok(());
    }
    println!("file      {}", ins.file);
    println!("unit      {}", ins.unit);
    let num = |x: f64| {
        // plain decimals for ordinary drawings, exponents for astronomical or tiny ones
        if x != 0.0 && !(1e-6..1e15).contains(&x.abs()) {
            format!("{x:e}")
        } else {
            format!("{x}")
        }
    };
    println!(
        "extent    x {} .. {}, y {} .. {}",
        num(ins.extent[0]),
        num(ins.extent[2]),
        num(ins.extent[1]),
        num(ins.extent[3])
    );
    if let Some(pl) = ins.plane {
        println!(
            "plane     origin {:?}, x axis {:?}, y axis {:?}",
            pl.origin, pl.u, pl.v
        );
    }
    println!("read      {}", counts(&ins.read));
    if !ins.skipped.is_empty() {
        println!("skipped   {}", counts(&ins.skipped));
    }
    println!("layers    {}", counts(&ins.layers));
    println!("regions   {}", ins.regions);
    for w in &ins.warnings {
        println!("warning   {w}");
    }
    println!("healing   {}", ins.heal_summary);
    println!(
        "model     {} vertices, {} edges, {} faces",
        ins.vertices,
        ins.edges,
        ins.faces.len()
    );
    for f in &ins.faces {
        println!(
            "  face {:>4}: {} hole{}, {} edges, {} embedded, area {:.6}{}{}",
            f.id,
            f.holes,
            if f.holes == 1 { "" } else { "s" },
            f.edges,
            f.embedded_edges,
            f.area,
            f.layer
                .as_ref()
                .map(|l| format!(", layer {l}"))
                .unwrap_or_default(),
            if f.removed { ", removed" } else { "" }
        );
    }
    for w in &ins.attr_warnings {
        println!("warning   {w}");
    }
    let Some(pr) = &ins.prediction else {
        println!(
            "predicted nothing: {}",
            ins.prediction_error.as_deref().unwrap_or("")
        );
        return Ok(());
    };
    println!(
        "predicted {} triangles, {} nodes, {} line elements, about {:.1} MB of mesh \
         ({} leaves, depth {}, partition in {:.1} ms)",
        pr.triangles,
        pr.nodes,
        pr.lines,
        pr.output_bytes as f64 / 1e6,
        pr.leaves,
        pr.max_depth,
        pr.seconds * 1e3
    );
    Ok(())
}

fn counts(m: &BTreeMap<String, usize>) -> String {
    if m.is_empty() {
        return "-".into();
    }
    m.iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}
