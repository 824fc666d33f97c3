#pragma once
// How long work reports its progress and is stopped: a callback that returns false makes the call
// throw fmloc::Cancelled (fmloc/error.hpp). Used by the pipeline (fmloc.hpp) and by align.hpp.
#include <functional>

#include "fmloc/export.hpp"

namespace fmloc {

// What long work reports as it goes.
struct FMLOC_API Progress {
  enum class Step {
    Build,          // map build: frames described (and given local features)
    Describe,       // query frames encoded and described
    LocalFeatures,  // query frames' local features extracted (align: both recordings' images)
    Verify,         // query frames' candidates verified with local features (align: each query image
                    // checked against every reference image)
  };
  Step step;
  int done = 0, total = 0;  // frames
  int processed = 0;        // frames this call worked on (a resumed build skips some), for a rate
  double seconds = 0;       // since the step began
};
// Returns false to stop the work: the call then throws fmloc::Cancelled.
using ProgressCallback = std::function<bool(const Progress&)>;

}  // namespace fmloc
