#pragma once
// The one exception type fmloc throws for bad input: a file that is not what it should be, a wrong
// shape, an unreachable server. Its message is a single line that names the file and the problem.
#include <stdexcept>
#include <string>

namespace fmloc {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace fmloc
