// Files a finished ModelJob writes: model.ply (x y z nx ny nz red green blue, binary),
// poses_par.txt (Middlebury layout, registered views only), model.json (counts, timings per
// stage, registered views, reprojection RMS, arena high-water).
#pragma once
#include <string>
#include <vector>

#include "algo/core/result.hpp"
#include "algo/model/model_job.hpp"

namespace magpie::model {

Status write_model_outputs(const std::string& dir, const ModelJob& job, const std::vector<std::string>& names,
                           const Intrinsics& K);
std::string summary_json(const ModelJob& job, const std::vector<std::string>& names);

}  // namespace magpie::model
