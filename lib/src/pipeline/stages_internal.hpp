#pragma once
// Private: the built-in stages. Each adapter (pipeline/stages/) declares its options once, in
// an OptionTable over the options struct it fills, and defines its StageInfo from that table;
// StageRegistry::builtin() (stages_builtin.cpp) registers them. The tables are declared here
// for the tests (tests/pipeline/test_option_tables.cpp).

#include <optional>
#include <string>

#include "fairmesh/algorithms/cage_fitting.hpp"
#include "fairmesh/algorithms/denoise.hpp"
#include "fairmesh/algorithms/improve.hpp"
#include "fairmesh/algorithms/simplify.hpp"
#include "fairmesh/algorithms/subdivision.hpp"
#include "fairmesh/algorithms/subdivision_scene.hpp"
#include "fairmesh/pipeline/pipeline.hpp"
#include "pipeline/option_table.hpp"

namespace fairmesh::detail {

/// What the "subdivide" stage runs with: the library's options plus the stage's own.
struct SubdivideStageOptions {
  SubdivideMeshOptions mesh;
  /// Read crease tags from the input (glTF mesh extras, OBJ `t` tags) while the mesh still
  /// has the file's vertices.
  bool read_creases = true;
};

/// What the "fit" stage runs with (the target file is read when the stage is created).
struct FitStageOptions {
  /// Mesh file to fit to; empty: the mesh before the pipeline's last connectivity change.
  std::string target;
  /// Empty: loop for all-triangle cages, catmark otherwise.
  std::optional<SubdivisionScheme> scheme;
  SubdivisionOptions refinement;
  CageFitOptions fit;
  /// Limit fits: the target is measured against the triangles of this many more levels.
  int surface_levels = 1;
  /// Write the fitted cage's subdivision surface instead of the cage.
  bool output_surface = false;
};

/// "denoise" (stage_denoise.cpp).
StageInfo denoise_stage_info();
const OptionTable<DenoiseOptions>& denoise_option_table();

/// "simplify" and "improve" (stages_simplify_improve.cpp).
StageInfo simplify_stage_info();
const OptionTable<SimplifyOptions>& simplify_option_table();
StageInfo improve_stage_info();
const OptionTable<ImproveOptions>& improve_option_table();

/// "subdivide": OpenSubdiv refinement (limit / refined) or the global
/// least-squares modes on subdivision connectivity (stage_subdivide.cpp).
StageInfo subdivide_stage_info();
const OptionTable<SubdivideStageOptions>& subdivide_option_table();

/// "fit": moves the mesh's vertices, as a subdivision cage, so that its
/// subdivision surface fits a target surface (stage_fit.cpp).
StageInfo fit_stage_info();
const OptionTable<FitStageOptions>& fit_option_table();

}  // namespace fairmesh::detail
