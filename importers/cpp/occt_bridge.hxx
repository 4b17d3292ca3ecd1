// The C++ side of the Open CASCADE bridge of qdconvert-importers (src/occt/ffi.rs).
//
// Every bridged function that can throw is declared `Result` on the Rust side; cxx calls
// it through `rust::behavior::trycatch`, defined here so that OCCT's own exceptions
// (`Standard_Failure`, which does not derive from std::exception, including the ones the
// OSD signal handler raises for access violations) become Rust errors, as do
// std::exception and anything else thrown.

#pragma once

#include "rust/cxx.h"

#include <Standard_Failure.hxx>
#include <TopTools_DataMapOfShapeInteger.hxx>
#include <TopTools_IndexedMapOfShape.hxx>
#include <TopoDS_Compound.hxx>
#include <TopoDS_Shape.hxx>

#include <cstdint>
#include <exception>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace rust {
namespace behavior {

// Turns any exception escaping a bridged call into a Rust `Err`.
template <typename Try, typename Fail>
static void trycatch(Try&& func, Fail&& fail) noexcept try {
  func();
} catch (const Standard_Failure& e) {
  // The bridge's own failures are plain Standard_Failure: their message says it all.
  std::string type = e.DynamicType()->Name();
  const char* msg = e.GetMessageString();
  bool has_msg = msg != nullptr && *msg != '\0';
  std::string text = type == "Standard_Failure" && has_msg ? std::string(msg)
                     : has_msg ? type + ": " + msg
                               : type;
  fail(text.c_str());
} catch (const std::exception& e) {
  fail(e.what());
} catch (...) {
  fail("unknown C++ exception");
}

}  // namespace behavior
}  // namespace rust

namespace qdc {

struct V3;
struct ReadParams;
struct ModelInfo;
struct CurveInfo;
struct PlaneFit;

// Source context of one face or edge, as collected from XCAF and the transfer process.
struct MetaRec {
  std::string kind;
  std::string source_id;
  std::string name;
  std::string layer;
  uint32_t layer_count = 0;
  bool has_color = false;
  uint8_t rgb[3] = {0, 0, 0};
};

// A read and healed model: the placed shapes, one index for every edge, and what reading
// and healing reported.
class Model {
 public:
  // Every healed, placed body of the file.
  TopoDS_Compound shape;
  // Faces in exploration order, each with an index into `metas`.
  TopTools_IndexedMapOfShape faces;
  std::vector<int> face_meta;
  // Every edge referenced so far (faces, free edges, sections), 1-based as OCCT maps are.
  TopTools_IndexedMapOfShape edges;
  // Edges that bound no face, with an index into `metas`.
  std::vector<std::pair<int, int>> free_edges;
  std::vector<MetaRec> metas;
  // Context of faces and edges (an index into `metas`), carried through healing.
  TopTools_DataMapOfShapeInteger sub_meta;
  std::vector<std::string> warnings;
  std::map<std::string, uint32_t> fixes;
  double file_tolerance = -1.0;
  double heal_tolerance = 0.0;
  double diagonal = 0.0;
  std::string unit;
  uint32_t roots = 0;
};

void init_occt(bool quiet_stdout);
std::unique_ptr<Model> read_model(const ReadParams& params);
ModelInfo model_info(Model& model);
CurveInfo edge_curve(Model& model, uint32_t edge);
rust::Vec<uint32_t> section(Model& model, V3 origin, V3 normal, rust::Vec<rust::String>& warnings);
PlaneFit fit_plane(const Model& model, rust::Slice<const uint32_t> edges, double tol);

}  // namespace qdc
