#pragma once
// Private: the 'denoise' pipeline stage (registered in stages_builtin.cpp).

#include "fairmesh/algorithms/denoise.hpp"
#include "fairmesh/pipeline/pipeline.hpp"

namespace fairmesh::detail {

/// Name, summary, option specs and factory of the 'denoise' stage.
StageInfo denoise_stage_info();

/// DenoiseOptions from the stage's validated options.
DenoiseOptions denoise_options_from(const StageOptions& options);

}  // namespace fairmesh::detail
