#pragma once
// The exceptions fmloc throws. Error is for bad input: a file that is not what it should be, a
// wrong shape, an unreachable server, an option out of range. Its message is a single line that
// names the file or option (as Struct::field) and the problem.
#include <stdexcept>
#include <string>

#include "fmloc/export.hpp"

namespace fmloc {

class FMLOC_API Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The work stopped because a progress callback returned false. Whatever was finished is kept: a
// stopped map build or download resumes when it runs again.
class FMLOC_API Cancelled : public Error {
 public:
  using Error::Error;
};

}  // namespace fmloc
