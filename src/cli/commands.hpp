#pragma once
// One function per fmloc command; each takes the arguments after the command's name and returns
// the exit status. Errors are thrown as fmloc::Error and printed by main.
#include <string>
#include <vector>

namespace fmloc::cli {

int run_embed(const std::vector<std::string>& args);
int run_tokenize(const std::vector<std::string>& args);
int run_bench(const std::vector<std::string>& args);
int run_map(const std::vector<std::string>& args);
int run_localize(const std::vector<std::string>& args);
int run_eval(const std::vector<std::string>& args);
int run_align(const std::vector<std::string>& args);
int run_landmarks(const std::vector<std::string>& args);
int run_labels(const std::vector<std::string>& args);
int run_demo(const std::vector<std::string>& args);
int run_models(const std::vector<std::string>& args);
int run_report(const std::vector<std::string>& args);

}  // namespace fmloc::cli
