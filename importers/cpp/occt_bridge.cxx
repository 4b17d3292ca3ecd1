// Reading, healing and exploring STEP and IGES models with Open CASCADE (7.6 or later;
// OCC_VERSION_HEX guards the places the API moved in 7.8) for qdconvert-importers. See
// src/occt/mod.rs for what the Rust side guarantees; this file
// does the OCCT work and hands plain data back:
//
//   read_model   STEPCAFControl_Reader / IGESCAFControl_Reader into an XCAF document (units
//                converted to millimetres), the assembly tree walked with its placements,
//                names, colours and layers; sewing (BRepBuilderAPI_Sewing) of bodies with
//                free edges and ShapeFix_Shape of everything, each repair counted.
//   model_info   every face: surface kind, plane (a plane, or a surface flat within
//                tolerance), area (BRepGProp), wires as ordered edge indices
//                (BRepTools_WireExplorer); the edges that bound no face.
//   edge_curve   one edge's exact curve (BRepAdaptor_Curve): line, circle, ellipse, or a
//                B-spline trimmed to the edge and made non-periodic; other kinds converted
//                by GeomConvert.
//   section      BRepAlgoAPI_Section of the model with a gp_Pln.
//   fit_plane    BRepBuilderAPI_FindPlane through a set of edges.
//
// Exceptions are not caught here except where one bad face or edge should not end the
// whole read; the bridge's trycatch (occt_bridge.hxx) turns the rest into Rust errors.

#include "qdconvert-importers/cpp/occt_bridge.hxx"
#include "qdconvert-importers/src/occt/ffi.rs.h"

#include <Standard_Version.hxx>

#include <BRepAdaptor_Curve.hxx>
#include <BRepAdaptor_Surface.hxx>
#include <BRepAlgoAPI_Section.hxx>
#include <BRepBndLib.hxx>
#include <BRepBuilderAPI_FindPlane.hxx>
#include <BRepBuilderAPI_Sewing.hxx>
#include <BRepGProp.hxx>
#include <BRepLib.hxx>
#include <BRepTools.hxx>
#include <BRepTools_WireExplorer.hxx>
#include <BRep_Builder.hxx>
#include <BRep_Tool.hxx>
#include <Bnd_Box.hxx>
#include <GProp_GProps.hxx>
#include <GeomConvert.hxx>
#include <GeomConvert_ApproxCurve.hxx>
#include <GeomLib_IsPlanarSurface.hxx>
#include <Geom_BSplineCurve.hxx>
#include <Geom_BezierCurve.hxx>
#include <Geom_Curve.hxx>
#include <Geom_Plane.hxx>
#include <Geom_Surface.hxx>
#include <Geom_TrimmedCurve.hxx>
#include <IFSelect_ReturnStatus.hxx>
#include <IGESCAFControl_Reader.hxx>
#include <IGESData_GlobalSection.hxx>
#include <IGESData_IGESEntity.hxx>
#include <IGESData_IGESModel.hxx>
#include <Interface_Check.hxx>
#include <Interface_CheckIterator.hxx>
#include <Interface_InterfaceModel.hxx>
#include <Interface_Static.hxx>
#include <Message.hxx>
#include <Message_Messenger.hxx>
#include <Message_ListOfMsg.hxx>
#include <Message_Msg.hxx>
#include <Message_Printer.hxx>
#include <Message_PrinterOStream.hxx>
#include <OSD.hxx>
#include <Precision.hxx>
#include <Quantity_Color.hxx>
#include <STEPCAFControl_Reader.hxx>
#include <STEPConstruct_UnitContext.hxx>
#include <STEPControl_Reader.hxx>
#include <ShapeBuild_ReShape.hxx>
#include <ShapeExtend_DataMapOfShapeListOfMsg.hxx>
#include <ShapeExtend_MsgRegistrator.hxx>
#include <ShapeFix_Shape.hxx>
#include <Standard_ErrorHandler.hxx>
#include <Standard_Failure.hxx>
#if OCC_VERSION_HEX >= 0x070800
#include <StepData_ConfParameters.hxx>
#include <StepData_Factors.hxx>
#endif
#include <StepData_StepModel.hxx>
#include <StepGeom_Curve.hxx>
#include <StepRepr_GlobalUncertaintyAssignedContext.hxx>
#include <StepRepr_GlobalUnitAssignedContext.hxx>
#include <StepGeom_GeomRepContextAndGlobUnitAssCtxAndGlobUncertaintyAssCtx.hxx>
#include <StepShape_TopologicalRepresentationItem.hxx>
#include <StepVisual_TessellatedItem.hxx>
#include <TColStd_Array1OfReal.hxx>
#include <TColStd_HSequenceOfExtendedString.hxx>
#include <TColStd_SequenceOfAsciiString.hxx>
#include <TColgp_Array1OfPnt.hxx>
#include <TCollection_AsciiString.hxx>
#include <TCollection_ExtendedString.hxx>
#include <TCollection_HAsciiString.hxx>
#include <TDF_Label.hxx>
#include <TDF_LabelSequence.hxx>
#include <TDataStd_Name.hxx>
#include <TDocStd_Document.hxx>
#include <TopExp.hxx>
#include <TopExp_Explorer.hxx>
#include <TopLoc_Location.hxx>
#include <TopTools_DataMapOfShapeInteger.hxx>
#include <TopTools_IndexedDataMapOfShapeListOfShape.hxx>
#include <TopTools_ListOfShape.hxx>
#include <TopoDS.hxx>
#include <TopoDS_Edge.hxx>
#include <TopoDS_Face.hxx>
#include <TopoDS_Iterator.hxx>
#include <TopoDS_Wire.hxx>
#include <TransferBRep.hxx>
#include <Transfer_Binder.hxx>
#include <Transfer_TransientProcess.hxx>
#include <XCAFApp_Application.hxx>
#include <XCAFDoc_ColorTool.hxx>
#include <XCAFDoc_ColorType.hxx>
#include <XCAFDoc_DocumentTool.hxx>
#include <XCAFDoc_LayerTool.hxx>
#include <XCAFDoc_ShapeTool.hxx>
#include <XSControl_TransferReader.hxx>
#include <XSControl_WorkSession.hxx>
#include <gp_Circ.hxx>
#include <gp_Elips.hxx>
#include <gp_Pln.hxx>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <csignal>
#include <cstring>
#include <iostream>
#include <memory>
#include <mutex>
#include <sstream>
#include <unordered_map>

#include <signal.h>

namespace qdc {

namespace {

// Deepest assembly nesting followed (a file whose references loop is cut off there).
constexpr int kMaxDepth = 64;
// At most this many load or check messages are quoted in one error or warning.
constexpr int kMaxQuoted = 5;

V3 v3(const gp_XYZ& p) { return V3{p.X(), p.Y(), p.Z()}; }
V3 v3(const gp_Pnt& p) { return v3(p.XYZ()); }
V3 v3(const gp_Dir& d) { return v3(d.XYZ()); }

std::string utf8(const TCollection_ExtendedString& s) {
  // The AsciiString constructor without a replacement character converts to UTF-8.
  TCollection_AsciiString a(s);
  return std::string(a.ToCString());
}

std::string failure_text(const Standard_Failure& e) {
  std::string type = e.DynamicType()->Name();
  const char* msg = e.GetMessageString();
  bool has_msg = msg != nullptr && *msg != '\0';
  if (type == "Standard_Failure" && has_msg) return msg;
  return has_msg ? type + ": " + msg : type;
}

// `StepShape_AdvancedFace` -> `ADVANCED_FACE`.
std::string step_type_name(const char* cls) {
  const char* p = std::strchr(cls, '_');
  p = p ? p + 1 : cls;
  std::string out;
  for (const char* c = p; *c; ++c) {
    if (std::isupper(static_cast<unsigned char>(*c)) && !out.empty()) out += '_';
    out += static_cast<char>(std::toupper(static_cast<unsigned char>(*c)));
  }
  return out;
}

MetaRec meta_of_label(const TDF_Label& label, const Handle(XCAFDoc_LayerTool) & layers) {
  MetaRec m;
  Handle(TDataStd_Name) name;
  if (label.FindAttribute(TDataStd_Name::GetID(), name)) {
    std::string n = utf8(name->Get());
    // XCAF names unnamed instances after their label entry ("=>[0:1:1:2]").
    if (!n.empty() && n.rfind("=>", 0) != 0) m.name = n;
  }
  Quantity_Color c;
#if OCC_VERSION_HEX >= 0x070800
  bool has_color = XCAFDoc_ColorTool::GetColor(label, XCAFDoc_ColorSurf, c) ||
                   XCAFDoc_ColorTool::GetColor(label, XCAFDoc_ColorGen, c);
#else
  // Before 7.8 the colour lookups are members of the document's colour tool.
  Handle(XCAFDoc_ColorTool) colors = XCAFDoc_DocumentTool::ColorTool(label);
  bool has_color = !colors.IsNull() && (colors->GetColor(label, XCAFDoc_ColorSurf, c) ||
                                        colors->GetColor(label, XCAFDoc_ColorGen, c));
#endif
  if (has_color) {
    Standard_Real r, g, b;
    c.Values(r, g, b, Quantity_TOC_sRGB);
    auto byte = [](Standard_Real x) {
      return static_cast<uint8_t>(std::lround(std::min(1.0, std::max(0.0, x)) * 255.0));
    };
    m.has_color = true;
    m.rgb[0] = byte(r);
    m.rgb[1] = byte(g);
    m.rgb[2] = byte(b);
  }
  if (!layers.IsNull()) {
    Handle(TColStd_HSequenceOfExtendedString) seq;
    if (layers->GetLayers(label, seq) && !seq.IsNull() && seq->Length() > 0) {
      m.layer = utf8(seq->Value(1));
      m.layer_count = static_cast<uint32_t>(seq->Length());
    }
  }
  return m;
}

// `over` on top of `base`: set fields of `over` win, except the name when `keep_name` and
// `base` has one.
MetaRec overlay(const MetaRec& base, const MetaRec& over, bool keep_name) {
  MetaRec m = base;
  if (!over.name.empty() && !(keep_name && !base.name.empty())) m.name = over.name;
  if (!over.layer.empty()) {
    m.layer = over.layer;
    m.layer_count = over.layer_count;
  }
  if (over.has_color) {
    m.has_color = true;
    std::memcpy(m.rgb, over.rgb, 3);
  }
  if (!over.kind.empty()) m.kind = over.kind;
  if (!over.source_id.empty()) m.source_id = over.source_id;
  return m;
}

MetaInfo meta_info(const MetaRec& m) {
  MetaInfo out;
  out.kind = rust::String(m.kind);
  out.source_id = rust::String(m.source_id);
  out.name = rust::String(m.name);
  out.layer = rust::String(m.layer);
  out.layer_count = m.layer_count;
  out.has_color = m.has_color;
  out.color = {m.rgb[0], m.rgb[1], m.rgb[2]};
  return out;
}

// One body of the file: a placed part shape and its context.
struct Body {
  TopoDS_Shape shape;
  int meta;
};

// Collects the bodies of an XCAF document and the context of their faces and edges.
class Collector {
 public:
  Collector(Model& model, const Handle(TDocStd_Document) & doc,
            const Handle(XSControl_WorkSession) & ws)
      : model_(model) {
    shapes_ = XCAFDoc_DocumentTool::ShapeTool(doc->Main());
    layers_ = XCAFDoc_DocumentTool::LayerTool(doc->Main());
    if (!ws.IsNull()) {
      imodel_ = ws->Model();
      Handle(XSControl_TransferReader) tr = ws->TransferReader();
      if (!tr.IsNull()) index_sources(tr->TransientProcess());
    }
  }

  // Walks the free shapes; returns the number of roots.
  uint32_t walk_document() {
    TDF_LabelSequence roots;
    shapes_->GetFreeShapes(roots);
    for (Standard_Integer i = 1; i <= roots.Length(); ++i) {
      walk(roots.Value(i), TopLoc_Location(), MetaRec(), 0);
    }
    return static_cast<uint32_t>(roots.Length());
  }

  // Adds a body without XCAF context (the reader's shapes when the document is empty).
  void add_plain(const TopoDS_Shape& s) { add_body(s, TopLoc_Location(), MetaRec(), TDF_Label()); }

  std::vector<Body> bodies;
  // Context of every face and edge of the bodies, before healing.
  TopTools_DataMapOfShapeInteger sub_meta;

 private:
  void walk(const TDF_Label& label, const TopLoc_Location& loc, const MetaRec& inherited,
            int depth) {
    if (depth > kMaxDepth) {
      model_.warnings.push_back("assembly nesting deeper than " + std::to_string(kMaxDepth) +
                                " levels: the deeper components are not read");
      return;
    }
    MetaRec here = meta_of_label(label, layers_);
    if (XCAFDoc_ShapeTool::IsReference(label)) {
      TDF_Label referred;
      if (!XCAFDoc_ShapeTool::GetReferredShape(label, referred)) return;
      TopLoc_Location placed = loc * XCAFDoc_ShapeTool::GetLocation(label);
      // An instance's colour and layer override its part's; the part's name (the product)
      // is preferred over the instance's, and the instance's over the assembly's.
      MetaRec part = meta_of_label(referred, layers_);
      MetaRec under = overlay(overlay(inherited, part, false), here, true);
      if (part.name.empty() && !here.name.empty()) under.name = here.name;
      walk_referred(referred, placed, under, depth + 1);
      return;
    }
    walk_referred(label, loc, overlay(inherited, here, false), depth + 1);
  }

  void walk_referred(const TDF_Label& label, const TopLoc_Location& loc, const MetaRec& m,
                     int depth) {
    if (XCAFDoc_ShapeTool::IsAssembly(label)) {
      TDF_LabelSequence comps;
      XCAFDoc_ShapeTool::GetComponents(label, comps, Standard_False);
      for (Standard_Integer i = 1; i <= comps.Length(); ++i) walk(comps.Value(i), loc, m, depth);
      return;
    }
    TopoDS_Shape s = XCAFDoc_ShapeTool::GetShape(label);
    if (s.IsNull()) return;
    add_body(s, loc, m, label);
  }

  void add_body(const TopoDS_Shape& proto, const TopLoc_Location& loc, const MetaRec& m,
                const TDF_Label& label) {
    TopoDS_Shape placed = proto.Moved(loc);
    int body_meta = static_cast<int>(model_.metas.size());
    model_.metas.push_back(m);
    bodies.push_back(Body{placed, body_meta});
    // Sub-shape labels (named or coloured faces and edges).
    if (!label.IsNull()) {
      TDF_LabelSequence subs;
      XCAFDoc_ShapeTool::GetSubShapes(label, subs);
      for (Standard_Integer i = 1; i <= subs.Length(); ++i) {
        TopoDS_Shape sub = XCAFDoc_ShapeTool::GetShape(subs.Value(i));
        if (sub.IsNull()) continue;
        MetaRec sm = overlay(m, meta_of_label(subs.Value(i), layers_), false);
        for (TopAbs_ShapeEnum t : {TopAbs_FACE, TopAbs_EDGE}) {
          for (TopExp_Explorer ex(sub.Moved(loc), t); ex.More(); ex.Next()) {
            bind(ex.Current(), sm);
          }
        }
      }
    }
    for (TopAbs_ShapeEnum t : {TopAbs_FACE, TopAbs_EDGE}) {
      for (TopExp_Explorer ex(placed, t); ex.More(); ex.Next()) {
        if (sub_meta.IsBound(ex.Current())) continue;
        bind(ex.Current(), m);
      }
    }
  }

  void bind(const TopoDS_Shape& s, const MetaRec& base) {
    MetaRec m = base;
    auto it = sources_.find(s.TShape().get());
    if (it != sources_.end() && !imodel_.IsNull()) {
      const Handle(Standard_Transient)& ent = it->second;
      Handle(TCollection_HAsciiString) lab = imodel_->StringLabel(ent);
      if (!lab.IsNull()) m.source_id = lab->ToCString();
      Handle(IGESData_IGESEntity) ig = Handle(IGESData_IGESEntity)::DownCast(ent);
      if (!ig.IsNull()) {
        m.kind = "IGES " + std::to_string(ig->TypeNumber());
        if (ig->FormNumber() != 0) m.kind += " form " + std::to_string(ig->FormNumber());
      } else {
        m.kind = step_type_name(ent->DynamicType()->Name());
      }
    }
    if (sub_meta.IsBound(s)) {
      model_.metas[sub_meta.Find(s)] = m;
    } else {
      sub_meta.Bind(s, static_cast<int>(model_.metas.size()));
      model_.metas.push_back(m);
    }
  }

  // The source entity of every face and edge the transfer produced, by TShape.
  void index_sources(const Handle(Transfer_TransientProcess) & tp) {
    if (tp.IsNull()) return;
    for (Standard_Integer i = 1; i <= tp->NbMapped(); ++i) {
      Handle(Transfer_Binder) b = tp->MapItem(i);
      if (b.IsNull()) continue;
      TopoDS_Shape s = TransferBRep::ShapeResult(b);
      if (s.IsNull()) continue;
      TopAbs_ShapeEnum t = s.ShapeType();
      if (t != TopAbs_FACE && t != TopAbs_EDGE) continue;
      sources_.emplace(s.TShape().get(), tp->Mapped(i));
    }
  }

  Model& model_;
  Handle(XCAFDoc_ShapeTool) shapes_;
  Handle(XCAFDoc_LayerTool) layers_;
  Handle(Interface_InterfaceModel) imodel_;
  std::unordered_map<const TopoDS_TShape*, Handle(Standard_Transient)> sources_;
};

// The first load and check messages of a work session, one per line.
std::string quote_checks(const Handle(XSControl_WorkSession) & ws, bool fails_only) {
  if (ws.IsNull()) return "";
  Interface_CheckIterator checks = ws->ModelCheckList();
  std::string out;
  int quoted = 0;
  for (checks.Start(); checks.More() && quoted < kMaxQuoted; checks.Next()) {
    const Handle(Interface_Check)& c = checks.Value();
    if (c.IsNull()) continue;
    for (Standard_Integer i = 1; i <= c->NbFails() && quoted < kMaxQuoted; ++i, ++quoted) {
      out += "\n  ";
      out += c->CFail(i);
    }
    if (fails_only) continue;
    for (Standard_Integer i = 1; i <= c->NbWarnings() && quoted < kMaxQuoted; ++i, ++quoted) {
      out += "\n  ";
      out += c->CWarning(i);
    }
  }
  return out;
}

int count_fails(const Handle(XSControl_WorkSession) & ws) {
  if (ws.IsNull()) return 0;
  Interface_CheckIterator checks = ws->ModelCheckList();
  int n = 0;
  for (checks.Start(); checks.More(); checks.Next()) {
    if (!checks.Value().IsNull()) n += checks.Value()->NbFails();
  }
  return n;
}

std::string status_text(IFSelect_ReturnStatus st) {
  switch (st) {
    case IFSelect_RetVoid:
      return "nothing was read (empty or not this format)";
    case IFSelect_RetDone:
      return "read";
    case IFSelect_RetError:
      return "the file could not be opened or is not in this format";
    case IFSelect_RetFail:
      return "the file could not be parsed";
    case IFSelect_RetStop:
      return "reading stopped";
  }
  return "unknown read status";
}

// Fails unless the read went through, quoting the reader's load messages.
void check_read(IFSelect_ReturnStatus st, const Handle(XSControl_WorkSession) & ws,
                const char* format) {
  if (st == IFSelect_RetDone) return;
  std::string msg = std::string(format) + " reader: " + status_text(st);
  std::string q = quote_checks(ws, true);
  if (!q.empty()) msg += "; first messages:" + q;
  throw Standard_Failure(msg.c_str());
}

// STEP: refuses a model with tessellated geometry only (no topology, no curves) before the
// transfer, which OCCT 7.8.1 does not survive for some such files; returns the largest
// stated length uncertainty in millimetres, or -1.
double inspect_step(const Handle(StepData_StepModel) & sm) {
  double uncertainty = -1.0;
  if (sm.IsNull()) return uncertainty;
  Standard_Integer topo = 0, curves = 0, tess = 0;
  for (Standard_Integer i = 1; i <= sm->NbEntities(); ++i) {
    const Handle(Standard_Transient)& ent = sm->Value(i);
    if (ent.IsNull()) continue;
    if (ent->IsKind(STANDARD_TYPE(StepShape_TopologicalRepresentationItem))) ++topo;
    else if (ent->IsKind(STANDARD_TYPE(StepGeom_Curve))) ++curves;
    else if (ent->IsKind(STANDARD_TYPE(StepVisual_TessellatedItem))) ++tess;
    if (ent->IsKind(STANDARD_TYPE(StepGeom_GeomRepContextAndGlobUnitAssCtxAndGlobUncertaintyAssCtx))) {
      Handle(StepGeom_GeomRepContextAndGlobUnitAssCtxAndGlobUncertaintyAssCtx) ctx =
          Handle(StepGeom_GeomRepContextAndGlobUnitAssCtxAndGlobUncertaintyAssCtx)::DownCast(ent);
      try {
        OCC_CATCH_SIGNALS
        STEPConstruct_UnitContext uc;
#if OCC_VERSION_HEX >= 0x070800
        StepData_Factors factors;
        factors.SetCascadeUnit(1.0);
        uc.ComputeFactors(ctx->GlobalUnitAssignedContext(), factors);
#else
        uc.ComputeFactors(ctx->GlobalUnitAssignedContext());
#endif
        uc.ComputeTolerance(ctx->GlobalUncertaintyAssignedContext());
        if (uc.HasUncertainty() && uc.LengthDone()) {
          double u = uc.Uncertainty() * uc.LengthFactor();
          if (u > 0.0 && std::isfinite(u)) uncertainty = std::max(uncertainty, u);
        }
      } catch (const Standard_Failure&) {
        // A malformed unit context: the uncertainty stays unknown.
      }
    }
  }
  if (topo == 0 && curves == 0 && tess > 0) {
    std::string msg = "the file holds only tessellated geometry (" + std::to_string(tess) +
                      " TESSELLATED_* entities) and no B-rep faces or curves; export it "
                      "as a B-rep (AP203/AP214/AP242 with faces) to mesh it";
    throw Standard_Failure(msg.c_str());
  }
  return uncertainty;
}

// Edges of `s` bounding exactly one face that are not seams or degenerated.
int count_free_edges(const TopoDS_Shape& s) {
  TopTools_IndexedDataMapOfShapeListOfShape anc;
  TopExp::MapShapesAndAncestors(s, TopAbs_EDGE, TopAbs_FACE, anc);
  int n = 0;
  for (Standard_Integer i = 1; i <= anc.Extent(); ++i) {
    const TopTools_ListOfShape& faces = anc(i);
    if (faces.Extent() != 1) continue;
    const TopoDS_Edge& e = TopoDS::Edge(anc.FindKey(i));
    if (BRep_Tool::Degenerated(e)) continue;
    if (BRep_Tool::IsClosed(e, TopoDS::Face(faces.First()))) continue;
    ++n;
  }
  return n;
}

int count_faces(const TopoDS_Shape& s) {
  TopTools_IndexedMapOfShape m;
  TopExp::MapShapes(s, TopAbs_FACE, m);
  return m.Extent();
}

// Maps every shape bound in `meta` to its images after a modification, by `image`.
template <typename Image>
void carry_meta(TopTools_DataMapOfShapeInteger& meta, Image image) {
  TopTools_DataMapOfShapeInteger out;
  for (TopTools_DataMapOfShapeInteger::Iterator it(meta); it.More(); it.Next()) {
    TopoDS_Shape img = image(it.Key());
    if (img.IsNull()) continue;
    TopAbs_ShapeEnum t = it.Key().ShapeType();
    bool found = false;
    for (TopExp_Explorer ex(img, t); ex.More(); ex.Next()) {
      found = true;
      if (!out.IsBound(ex.Current())) out.Bind(ex.Current(), it.Value());
    }
    if (!found && img.ShapeType() == t && !out.IsBound(img)) out.Bind(img, it.Value());
  }
  meta = out;
}

// Key of a face's surface with its placement, which healing keeps when it rebuilds wires.
std::pair<const void*, size_t> surface_key(const TopoDS_Face& f) {
  TopLoc_Location loc;
  const Handle(Geom_Surface)& s = BRep_Tool::Surface(f, loc);
#if OCC_VERSION_HEX >= 0x070800
  return {s.get(), loc.HashCode()};
#else
  return {s.get(), static_cast<size_t>(loc.HashCode(IntegerLast()))};
#endif
}

// Heals the bodies: sewing of those with free edges, then ShapeFix_Shape of everything.
TopoDS_Shape heal(Model& model, std::vector<Body>& bodies, TopTools_DataMapOfShapeInteger& meta,
                  double tol, double max_tol) {
  std::map<std::pair<const void*, size_t>, int> by_surface;
  for (TopTools_DataMapOfShapeInteger::Iterator it(meta); it.More(); it.Next()) {
    if (it.Key().ShapeType() == TopAbs_FACE) {
      by_surface.emplace(surface_key(TopoDS::Face(it.Key())), it.Value());
    }
  }

  BRep_Builder bb;
  TopoDS_Compound all;
  bb.MakeCompound(all);

  std::vector<const Body*> open;
  int open_faces = 0, free_before = 0;
  for (const Body& b : bodies) {
    int free = count_free_edges(b.shape);
    if (free > 0) {
      open.push_back(&b);
      open_faces += count_faces(b.shape);
      free_before += free;
    } else {
      bb.Add(all, b.shape);
    }
  }
  if (open_faces >= 2) {
    BRepBuilderAPI_Sewing sew(tol, Standard_True, Standard_True, Standard_True, Standard_False);
    for (const Body* b : open) sew.Add(b->shape);
    sew.Perform();
    TopoDS_Shape sewn = sew.SewedShape();
    if (sewn.IsNull()) {
      model.warnings.push_back("sewing returned nothing; the faces are kept unsewn");
      for (const Body* b : open) bb.Add(all, b->shape);
    } else {
      int free_after = count_free_edges(sewn);
      if (free_after < free_before) {
        model.fixes["sewing: free edges joined to a neighbouring face's edge"] +=
            static_cast<uint32_t>(free_before - free_after);
      }
      if (sew.NbMultipleEdges() > 0) {
        model.fixes["sewing: edges shared by more than two faces"] +=
            static_cast<uint32_t>(sew.NbMultipleEdges());
      }
      if (sew.NbDegeneratedShapes() > 0) {
        model.fixes["sewing: degenerated shapes removed"] +=
            static_cast<uint32_t>(sew.NbDegeneratedShapes());
      }
      if (sew.NbDeletedFaces() > 0) {
        model.fixes["sewing: faces deleted"] += static_cast<uint32_t>(sew.NbDeletedFaces());
      }
      carry_meta(meta, [&](const TopoDS_Shape& s) -> TopoDS_Shape {
        if (sew.IsModifiedSubShape(s)) return sew.ModifiedSubShape(s);
        if (sew.IsModified(s)) return sew.Modified(s);
        return s;
      });
      bb.Add(all, sewn);
    }
  } else {
    for (const Body* b : open) bb.Add(all, b->shape);
  }

  ShapeFix_Shape fix(all);
  Handle(ShapeExtend_MsgRegistrator) reg = new ShapeExtend_MsgRegistrator;
  fix.SetMsgRegistrator(reg);
  fix.SetPrecision(tol);
  fix.SetMinTolerance(std::min(tol, Precision::Confusion()));
  fix.SetMaxTolerance(max_tol);
  fix.Perform();
  TopoDS_Shape result = fix.Shape();
  size_t counted = 0;
  for (ShapeExtend_DataMapOfShapeListOfMsg::Iterator it(reg->MapShape()); it.More(); it.Next()) {
    for (Message_ListOfMsg::Iterator m(it.Value()); m.More(); m.Next()) {
      Message_Msg msg = m.Value();
      std::string text = utf8(msg.Get());
      if (text.empty()) text = utf8(msg.Original());
      model.fixes["ShapeFix: " + text] += 1;
      ++counted;
    }
  }
  if (counted == 0 && !result.IsSame(all)) {
    model.fixes["ShapeFix: shapes rebuilt (no detail reported)"] += 1;
  }
  Handle(ShapeBuild_ReShape) ctx = fix.Context();
  if (!ctx.IsNull()) {
    carry_meta(meta, [&](const TopoDS_Shape& s) { return ctx->Value(s); });
  }
  // Faces whose history was lost keep the context of their surface.
  for (TopExp_Explorer ex(result, TopAbs_FACE); ex.More(); ex.Next()) {
    if (meta.IsBound(ex.Current())) continue;
    auto it = by_surface.find(surface_key(TopoDS::Face(ex.Current())));
    if (it != by_surface.end()) meta.Bind(ex.Current(), it->second);
  }
  return result;
}

std::string surface_name(GeomAbs_SurfaceType t) {
  switch (t) {
    case GeomAbs_Plane: return "plane";
    case GeomAbs_Cylinder: return "cylinder";
    case GeomAbs_Cone: return "cone";
    case GeomAbs_Sphere: return "sphere";
    case GeomAbs_Torus: return "torus";
    case GeomAbs_BezierSurface: return "Bezier surface";
    case GeomAbs_BSplineSurface: return "B-spline surface";
    case GeomAbs_SurfaceOfRevolution: return "surface of revolution";
    case GeomAbs_SurfaceOfExtrusion: return "surface of extrusion";
    case GeomAbs_OffsetSurface: return "offset surface";
    case GeomAbs_OtherSurface: return "other surface";
  }
  return "other surface";
}

std::string curve_name(GeomAbs_CurveType t) {
  switch (t) {
    case GeomAbs_Line: return "line";
    case GeomAbs_Circle: return "circle";
    case GeomAbs_Ellipse: return "ellipse";
    case GeomAbs_Hyperbola: return "hyperbola";
    case GeomAbs_Parabola: return "parabola";
    case GeomAbs_BezierCurve: return "Bezier curve";
    case GeomAbs_BSplineCurve: return "B-spline curve";
    case GeomAbs_OffsetCurve: return "offset curve";
    case GeomAbs_OtherCurve: return "other curve";
  }
  return "other curve";
}

// Largest tolerance of a shape and its sub-shapes.
double max_tolerance(const TopoDS_Shape& s) {
  double t = 0.0;
  for (TopExp_Explorer ex(s, TopAbs_VERTEX); ex.More(); ex.Next())
    t = std::max(t, BRep_Tool::Tolerance(TopoDS::Vertex(ex.Current())));
  for (TopExp_Explorer ex(s, TopAbs_EDGE); ex.More(); ex.Next())
    t = std::max(t, BRep_Tool::Tolerance(TopoDS::Edge(ex.Current())));
  if (s.ShapeType() == TopAbs_FACE) t = std::max(t, BRep_Tool::Tolerance(TopoDS::Face(s)));
  return t;
}

LoopInfo explore_wire(Model& model, const TopoDS_Wire& wire, const TopoDS_Face& face, bool outer) {
  LoopInfo li{};
  li.outer = outer;
  li.degenerated = 0;
  li.seams = 0;
  li.unordered = false;
  std::vector<TopoDS_Edge> ordered;
  Standard_Integer stored = 0;
  for (TopoDS_Iterator it(wire); it.More(); it.Next()) {
    if (it.Value().ShapeType() == TopAbs_EDGE) ++stored;
  }
  try {
    OCC_CATCH_SIGNALS
    for (BRepTools_WireExplorer we(wire, face); we.More(); we.Next()) ordered.push_back(we.Current());
  } catch (const Standard_Failure&) {
    ordered.clear();
  }
  if (static_cast<Standard_Integer>(ordered.size()) != stored) {
    li.unordered = true;
    ordered.clear();
    for (TopoDS_Iterator it(wire); it.More(); it.Next()) {
      if (it.Value().ShapeType() == TopAbs_EDGE) ordered.push_back(TopoDS::Edge(it.Value()));
    }
  }
  for (const TopoDS_Edge& e : ordered) {
    if (BRep_Tool::Degenerated(e)) {
      ++li.degenerated;
      continue;
    }
    if (BRep_Tool::IsClosed(e, face)) {
      ++li.seams;
      continue;
    }
    Standard_Integer idx = model.edges.FindIndex(e);
    if (idx == 0) idx = model.edges.Add(e);
    LoopEdge le;
    le.edge = static_cast<uint32_t>(idx - 1);
    le.reversed = e.Orientation() == TopAbs_REVERSED;
    li.edges.push_back(le);
  }
  return li;
}

FaceInfo explore_face(Model& model, const TopoDS_Face& face, double heal_tol) {
  FaceInfo fi{};
  fi.planar = false;
  fi.flat_by_fit = false;
  fi.area = 0.0;
  fi.tolerance = max_tolerance(face);
  BRepAdaptor_Surface surf(face, Standard_False);
  fi.surface = rust::String(surface_name(surf.GetType()));
  double flat_tol = std::max(heal_tol, BRep_Tool::Tolerance(face));
  if (surf.GetType() == GeomAbs_Plane) {
    gp_Pln pl = surf.Plane();
    fi.planar = true;
    fi.origin = v3(pl.Location());
    fi.normal = v3(pl.Axis().Direction());
  } else if (surf.GetType() != GeomAbs_Cylinder && surf.GetType() != GeomAbs_Cone &&
             surf.GetType() != GeomAbs_Sphere && surf.GetType() != GeomAbs_Torus) {
    Handle(Geom_Surface) gs = BRep_Tool::Surface(face);
    if (!gs.IsNull()) {
      GeomLib_IsPlanarSurface ip(gs, flat_tol);
      if (ip.IsPlanar()) {
        fi.planar = true;
        fi.flat_by_fit = true;
        fi.origin = v3(ip.Plan().Location());
        fi.normal = v3(ip.Plan().Axis().Direction());
      }
    }
  }
  GProp_GProps props;
  BRepGProp::SurfaceProperties(face, props);
  fi.area = std::abs(props.Mass());
  fi.centroid = v3(props.CentreOfMass());
  TopoDS_Wire outer = BRepTools::OuterWire(face);
  if (!outer.IsNull()) fi.loops.push_back(explore_wire(model, outer, face, true));
  for (TopoDS_Iterator it(face); it.More(); it.Next()) {
    if (it.Value().ShapeType() != TopAbs_WIRE) continue;
    const TopoDS_Wire& w = TopoDS::Wire(it.Value());
    if (!outer.IsNull() && w.IsSame(outer)) continue;
    fi.loops.push_back(explore_wire(model, w, face, false));
  }
  return fi;
}

// A B-spline copy of `bs` over [first, last], non-periodic.
Handle(Geom_BSplineCurve) trimmed_bspline(const Handle(Geom_BSplineCurve) & bs, double first,
                                          double last) {
  Handle(Geom_BSplineCurve) b = Handle(Geom_BSplineCurve)::DownCast(bs->Copy());
  double pc = Precision::PConfusion();
  if (b->IsPeriodic()) {
    double period = b->Period();
    if (last - first >= period - pc) {
      // The whole closed curve (from the curve's own start, which is where the loop closes
      // just as well).
      b->SetNotPeriodic();
      return b;
    }
    b->Segment(first, last);
  } else if (first > b->FirstParameter() + pc || last < b->LastParameter() - pc) {
    b->Segment(std::max(first, b->FirstParameter()), std::min(last, b->LastParameter()));
  }
  if (b->IsPeriodic()) b->SetNotPeriodic();
  return b;
}

void fill_bspline(CurveInfo& ci, const Handle(Geom_BSplineCurve) & b) {
  ci.kind = CurveKind::BSpline;
  ci.degree = static_cast<uint32_t>(b->Degree());
  ci.first = b->FirstParameter();
  ci.last = b->LastParameter();
  const TColgp_Array1OfPnt& poles = b->Poles();
  for (Standard_Integer i = poles.Lower(); i <= poles.Upper(); ++i) {
    ci.poles.push_back(poles(i).X());
    ci.poles.push_back(poles(i).Y());
    ci.poles.push_back(poles(i).Z());
  }
  if (b->IsRational()) {
    const TColStd_Array1OfReal* w = b->Weights();
    if (w != nullptr) {
      for (Standard_Integer i = w->Lower(); i <= w->Upper(); ++i) ci.weights.push_back((*w)(i));
    }
  }
  const TColStd_Array1OfReal& knots = b->KnotSequence();
  for (Standard_Integer i = knots.Lower(); i <= knots.Upper(); ++i) ci.knots.push_back(knots(i));
  ci.p0 = v3(b->Value(ci.first));
  ci.p1 = v3(b->Value(ci.last));
}

}  // namespace

void init_occt(bool quiet_stdout) {
  static std::once_flag once;
  std::call_once(once, [] {
    // OCCT's handlers turn access violations into exceptions; the interactive signals keep
    // whatever handlers the program had (OCCT would make SIGINT a mere flag).
    const int keep[] = {SIGINT, SIGHUP, SIGQUIT};
    struct sigaction saved[3];
    for (int i = 0; i < 3; ++i) sigaction(keep[i], nullptr, &saved[i]);
    OSD::SetSignal(Standard_False);
    for (int i = 0; i < 3; ++i) sigaction(keep[i], &saved[i], nullptr);
    // Messages are collected from the readers' check lists; nothing is printed.
    const Handle(Message_Messenger)& msgr = Message::DefaultMessenger();
    if (!msgr.IsNull()) msgr->RemovePrinters(STANDARD_TYPE(Message_PrinterOStream));
  });
  if (quiet_stdout) std::cout.rdbuf(std::cerr.rdbuf());
}

std::unique_ptr<Model> read_model(const ReadParams& params) {
  auto model = std::make_unique<Model>();
  std::string path(params.path);

  Handle(TDocStd_Document) doc;
  XCAFApp_Application::GetApplication()->NewDocument("MDTV-XCAF", doc);
  if (doc.IsNull()) throw Standard_Failure("could not create an XCAF document");
  // Coordinates in millimetres, whatever the file's unit.
  XCAFDoc_DocumentTool::SetLengthUnit(doc, 1.0, UnitsMethods_LengthUnit_Millimeter);

  Handle(XSControl_WorkSession) ws;
  std::vector<TopoDS_Shape> plain;
  if (params.iges) {
    IGESCAFControl_Reader reader;
    reader.SetColorMode(Standard_True);
    reader.SetNameMode(Standard_True);
    reader.SetLayerMode(Standard_True);
    IFSelect_ReturnStatus st = reader.ReadFile(path.c_str());
    ws = reader.WS();
    check_read(st, ws, "IGES");
    Handle(IGESData_IGESModel) im = reader.IGESModel();
    if (im.IsNull()) throw Standard_Failure("IGES reader: no model");
    const IGESData_GlobalSection& gs = im->GlobalSection();
    Standard_Integer flag = gs.UnitFlag();
    if (flag < 1 || flag > 11) {
      std::string name = gs.UnitName().IsNull() ? "" : gs.UnitName()->ToCString();
      std::string msg = "IGES global section: unit flag " + std::to_string(flag) +
                        " (unit name \"" + name + "\") is not a valid unit (1 to 11); the " +
                        "header is malformed and the coordinates cannot be scaled";
      throw Standard_Failure(msg.c_str());
    }
    double unit_mm = gs.UnitValue();
    model->unit = gs.UnitName().IsNull() ? std::to_string(flag) : gs.UnitName()->ToCString();
    if (gs.Resolution() > 0.0 && unit_mm > 0.0) model->file_tolerance = gs.Resolution() * unit_mm;
    if (count_fails(ws) > 0) {
      model->warnings.push_back("IGES reader: " + std::to_string(count_fails(ws)) +
                                " load failure(s); first:" + quote_checks(ws, true));
    }
    if (!reader.Transfer(doc)) {
      std::string msg = "IGES reader: nothing could be transferred to shapes";
      std::string q = quote_checks(ws, true);
      if (!q.empty()) msg += "; first messages:" + q;
      throw Standard_Failure(msg.c_str());
    }
    for (Standard_Integer i = 1; i <= reader.NbShapes(); ++i) plain.push_back(reader.Shape(i));
  } else {
    STEPCAFControl_Reader reader;
    reader.SetColorMode(Standard_True);
    reader.SetNameMode(Standard_True);
    reader.SetLayerMode(Standard_True);
#if OCC_VERSION_HEX >= 0x070800
    StepData_ConfParameters conf;
    conf.InitFromStatic();
    // Tessellated representations are not meshable geometry here; B-rep only.
    conf.ReadTessellated = StepData_ConfParameters::RWMode_Tessellated_Off;
    IFSelect_ReturnStatus st = reader.ReadFile(path.c_str(), conf);
#else
    // 7.6 does not transfer tessellated representations at all; 7.7 has the switch as a
    // static parameter.
    if (Interface_Static::IsPresent("read.step.tessellated"))
      Interface_Static::SetIVal("read.step.tessellated", 0);
    IFSelect_ReturnStatus st = reader.ReadFile(path.c_str());
#endif
    ws = reader.ChangeReader().WS();
    check_read(st, ws, "STEP");
    Handle(StepData_StepModel) sm = reader.ChangeReader().StepModel();
    model->file_tolerance = inspect_step(sm);
    TColStd_SequenceOfAsciiString len, ang, solid;
    reader.ChangeReader().FileUnits(len, ang, solid);
    for (Standard_Integer i = 1; i <= len.Length(); ++i) {
      std::string u = len.Value(i).ToCString();
      if (model->unit.find(u) != std::string::npos) continue;
      if (!model->unit.empty()) model->unit += ", ";
      model->unit += u;
    }
    if (count_fails(ws) > 0) {
      model->warnings.push_back("STEP reader: " + std::to_string(count_fails(ws)) +
                                " load failure(s); first:" + quote_checks(ws, true));
    }
    if (!reader.Transfer(doc)) {
      std::string msg = "STEP reader: no shape could be transferred (no B-rep or wireframe "
                        "geometry found)";
      std::string q = quote_checks(ws, true);
      if (!q.empty()) msg += "; first messages:" + q;
      throw Standard_Failure(msg.c_str());
    }
    STEPControl_Reader& r = reader.ChangeReader();
    for (Standard_Integer i = 1; i <= r.NbShapes(); ++i) plain.push_back(r.Shape(i));
  }

  Collector col(*model, doc, ws);
  model->roots = col.walk_document();
  if (col.bodies.empty()) {
    for (const TopoDS_Shape& s : plain) {
      if (!s.IsNull()) col.add_plain(s);
    }
    if (!col.bodies.empty()) {
      model->warnings.push_back("no XCAF shapes: the reader's shapes are used without names");
      model->roots = static_cast<uint32_t>(col.bodies.size());
    }
  }
  if (col.bodies.empty()) throw Standard_Failure("the file holds no shapes");

  Bnd_Box box;
  for (const Body& b : col.bodies) BRepBndLib::Add(b.shape, box);
  if (!box.IsVoid()) model->diagonal = std::sqrt(box.SquareExtent());

  double tol;
  if (params.has_heal_tol) {
    tol = params.heal_tol;
  } else if (model->file_tolerance > 0.0) {
    tol = model->file_tolerance;
  } else {
    tol = std::max(Precision::Confusion(), 1e-7 * model->diagonal);
  }
  model->heal_tolerance = tol;
  double max_tol = std::max(tol, 1e-4 * model->diagonal);

  TopoDS_Shape healed = heal(*model, col.bodies, col.sub_meta, tol, max_tol);

  BRep_Builder bb;
  bb.MakeCompound(model->shape);
  bb.Add(model->shape, healed);

  // A default context for shapes whose history was lost entirely.
  int none = static_cast<int>(model->metas.size());
  model->metas.push_back(MetaRec());

  TopExp::MapShapes(model->shape, TopAbs_FACE, model->faces);
  for (Standard_Integer i = 1; i <= model->faces.Extent(); ++i) {
    const TopoDS_Shape& f = model->faces(i);
    model->face_meta.push_back(col.sub_meta.IsBound(f) ? col.sub_meta.Find(f) : none);
  }
  TopTools_IndexedMapOfShape in_faces;
  for (Standard_Integer i = 1; i <= model->faces.Extent(); ++i) {
    TopExp::MapShapes(model->faces(i), TopAbs_EDGE, in_faces);
  }
  TopTools_IndexedMapOfShape all_edges;
  TopExp::MapShapes(model->shape, TopAbs_EDGE, all_edges);
  for (Standard_Integer i = 1; i <= all_edges.Extent(); ++i) {
    const TopoDS_Shape& e = all_edges(i);
    if (in_faces.Contains(e)) continue;
    if (BRep_Tool::Degenerated(TopoDS::Edge(e))) continue;
    Standard_Integer idx = model->edges.Add(e);
    model->free_edges.emplace_back(idx - 1, col.sub_meta.IsBound(e) ? col.sub_meta.Find(e) : none);
  }
  model->sub_meta = col.sub_meta;
  return model;
}

ModelInfo model_info(Model& model) {
  // Exploring faces adds their edges to the edge map.
  ModelInfo info{};
  for (Standard_Integer i = 1; i <= model.faces.Extent(); ++i) {
    const TopoDS_Face& f = TopoDS::Face(model.faces(i));
    FaceInfo fi{};
    try {
      OCC_CATCH_SIGNALS
      fi = explore_face(model, f, model.heal_tolerance);
    } catch (const Standard_Failure& e) {
      fi = FaceInfo();
      fi.planar = false;
      fi.error = rust::String(failure_text(e));
    }
    fi.meta = meta_info(model.metas[model.face_meta[i - 1]]);
    info.faces.push_back(std::move(fi));
  }
  for (const auto& fe : model.free_edges) {
    FreeEdge e;
    e.edge = static_cast<uint32_t>(fe.first);
    e.meta = meta_info(model.metas[fe.second]);
    info.free_edges.push_back(std::move(e));
  }
  for (const std::string& w : model.warnings) info.warnings.push_back(rust::String(w));
  for (const auto& f : model.fixes) {
    FixCount c;
    c.what = rust::String(f.first);
    c.count = f.second;
    info.fixes.push_back(std::move(c));
  }
  info.file_tolerance = model.file_tolerance;
  info.heal_tolerance = model.heal_tolerance;
  info.unit = rust::String(model.unit);
  info.diagonal = model.diagonal;
  info.roots = model.roots;
  TopTools_IndexedMapOfShape solids, shells;
  TopExp::MapShapes(model.shape, TopAbs_SOLID, solids);
  TopExp::MapShapes(model.shape, TopAbs_SHELL, shells);
  info.solids = static_cast<uint32_t>(solids.Extent());
  info.shells = static_cast<uint32_t>(shells.Extent());
  info.edges = static_cast<uint32_t>(model.edges.Extent());
  return info;
}

CurveInfo edge_curve(Model& model, uint32_t edge) {
  if (edge >= static_cast<uint32_t>(model.edges.Extent())) {
    throw Standard_Failure("edge index out of range");
  }
  TopoDS_Edge e = TopoDS::Edge(model.edges(static_cast<Standard_Integer>(edge) + 1));
  CurveInfo ci{};
  ci.kind = CurveKind::Degenerate;
  ci.first = ci.last = 0.0;
  ci.r1 = ci.r2 = 0.0;
  ci.degree = 0;
  ci.approx_error = 0.0;
  ci.tolerance = BRep_Tool::Tolerance(e);
  if (model.sub_meta.IsBound(e)) ci.meta = meta_info(model.metas[model.sub_meta.Find(e)]);
  if (BRep_Tool::Degenerated(e)) return ci;
  if (!BRep_Tool::IsGeometric(e)) {
    // Only curves on surfaces (some IGES trimmed surfaces): build the 3D curve.
    BRepLib::BuildCurve3d(e, std::max(ci.tolerance, Precision::Confusion()));
    ci.converted_from = rust::String("curve on surface");
  }
  BRepAdaptor_Curve c(e);
  ci.first = c.FirstParameter();
  ci.last = c.LastParameter();
  switch (c.GetType()) {
    case GeomAbs_Line:
      ci.kind = CurveKind::Line;
      ci.p0 = v3(c.Value(ci.first));
      ci.p1 = v3(c.Value(ci.last));
      return ci;
    case GeomAbs_Circle: {
      gp_Circ circ = c.Circle();
      ci.kind = CurveKind::Circle;
      ci.center = v3(circ.Location());
      ci.xdir = v3(circ.XAxis().Direction());
      ci.ydir = v3(circ.YAxis().Direction());
      ci.r1 = ci.r2 = circ.Radius();
      ci.p0 = v3(c.Value(ci.first));
      ci.p1 = v3(c.Value(ci.last));
      return ci;
    }
    case GeomAbs_Ellipse: {
      gp_Elips el = c.Ellipse();
      ci.kind = CurveKind::Ellipse;
      ci.center = v3(el.Location());
      ci.xdir = v3(el.XAxis().Direction());
      ci.ydir = v3(el.YAxis().Direction());
      ci.r1 = el.MajorRadius();
      ci.r2 = el.MinorRadius();
      ci.p0 = v3(c.Value(ci.first));
      ci.p1 = v3(c.Value(ci.last));
      return ci;
    }
    case GeomAbs_BSplineCurve:
      fill_bspline(ci, trimmed_bspline(c.BSpline(), ci.first, ci.last));
      return ci;
    case GeomAbs_BezierCurve: {
      Handle(Geom_BSplineCurve) b = GeomConvert::CurveToBSplineCurve(c.Bezier());
      ci.converted_from = rust::String("Bezier curve");
      fill_bspline(ci, trimmed_bspline(b, ci.first, ci.last));
      return ci;
    }
    default:
      break;
  }
  // Conics without an exact kind here and general curves: exact conversion where
  // GeomConvert has one, else an approximation within the edge tolerance.
  ci.converted_from = rust::String(curve_name(c.GetType()));
  TopLoc_Location loc;
  Standard_Real f, l;
  Handle(Geom_Curve) gc = BRep_Tool::Curve(e, loc, f, l);
  if (!gc.IsNull() && c.GetType() != GeomAbs_OffsetCurve && c.GetType() != GeomAbs_OtherCurve) {
    try {
      OCC_CATCH_SIGNALS
      Handle(Geom_Curve) placed = Handle(Geom_Curve)::DownCast(gc->Transformed(loc.Transformation()));
      Handle(Geom_TrimmedCurve) tc = new Geom_TrimmedCurve(placed, f, l);
      Handle(Geom_BSplineCurve) b = GeomConvert::CurveToBSplineCurve(tc);
      if (!b.IsNull()) {
        if (b->IsPeriodic()) b->SetNotPeriodic();
        fill_bspline(ci, b);
        return ci;
      }
    } catch (const Standard_Failure&) {
      // Fall through to the approximation.
    }
  }
  double tol = std::max(ci.tolerance, Precision::Confusion());
  Handle(BRepAdaptor_Curve) hc = new BRepAdaptor_Curve(e);
  GeomConvert_ApproxCurve approx(hc, tol, GeomAbs_C2, 200, 9);
  if (!approx.HasResult()) throw Standard_Failure("the curve could not be converted to a B-spline");
  Handle(Geom_BSplineCurve) b = approx.Curve();
  if (b->IsPeriodic()) b->SetNotPeriodic();
  ci.approx_error = approx.MaxError();
  fill_bspline(ci, b);
  return ci;
}

rust::Vec<uint32_t> section(Model& model, V3 origin, V3 normal, rust::Vec<rust::String>& warnings) {
  gp_Pln pl(gp_Pnt(origin.x, origin.y, origin.z), gp_Dir(normal.x, normal.y, normal.z));
  // Only faces take part: free edges meet a plane in points.
  BRep_Builder bb;
  TopoDS_Compound faces;
  bb.MakeCompound(faces);
  for (Standard_Integer i = 1; i <= model.faces.Extent(); ++i) bb.Add(faces, model.faces(i));
  rust::Vec<uint32_t> out;
  if (model.faces.Extent() == 0) return out;
  BRepAlgoAPI_Section sec(faces, pl, Standard_False);
  sec.Approximation(Standard_True);
  sec.ComputePCurveOn1(Standard_False);
  sec.SetFuzzyValue(model.heal_tolerance);
  sec.Build();
  if (sec.HasWarnings()) {
    std::ostringstream os;
    sec.DumpWarnings(os);
    std::string w = os.str();
    while (!w.empty() && (w.back() == '\n' || w.back() == ' ')) w.pop_back();
    if (!w.empty()) warnings.push_back(rust::String("plane section: " + w));
  }
  if (!sec.IsDone() || sec.HasErrors()) {
    std::ostringstream os;
    sec.DumpErrors(os);
    std::string msg = "the plane section failed: " + os.str();
    throw Standard_Failure(msg.c_str());
  }
  TopTools_IndexedMapOfShape edges;
  TopExp::MapShapes(sec.Shape(), TopAbs_EDGE, edges);
  for (Standard_Integer i = 1; i <= edges.Extent(); ++i) {
    if (BRep_Tool::Degenerated(TopoDS::Edge(edges(i)))) continue;
    Standard_Integer idx = model.edges.Add(edges(i));
    out.push_back(static_cast<uint32_t>(idx - 1));
  }
  return out;
}

PlaneFit fit_plane(const Model& model, rust::Slice<const uint32_t> edges, double tol) {
  BRep_Builder bb;
  TopoDS_Compound c;
  bb.MakeCompound(c);
  for (uint32_t e : edges) {
    if (e >= static_cast<uint32_t>(model.edges.Extent())) throw Standard_Failure("edge index out of range");
    bb.Add(c, model.edges(static_cast<Standard_Integer>(e) + 1));
  }
  PlaneFit pf{};
  pf.found = false;
  BRepBuilderAPI_FindPlane fp(c, tol);
  if (fp.Found()) {
    gp_Pln pl = fp.Plane()->Pln();
    pf.found = true;
    pf.origin = v3(pl.Location());
    pf.normal = v3(pl.Axis().Direction());
  }
  return pf;
}

}  // namespace qdc
