#include "descriptor/scene_encoders.hpp"

#include <map>
#include <mutex>

namespace fmloc {
namespace {

struct Schemes {
  std::mutex mutex;
  std::map<std::string, SceneEncoderFactory> by_prefix;
};

Schemes& schemes() {
  static Schemes s;
  return s;
}

}  // namespace

void register_scene_encoder_scheme(const std::string& prefix, SceneEncoderFactory factory) {
  Schemes& s = schemes();
  const std::lock_guard lock(s.mutex);
  s.by_prefix[prefix] = std::move(factory);
}

SceneEncoderFactory find_scene_encoder_scheme(const std::string& model) {
  Schemes& s = schemes();
  const std::lock_guard lock(s.mutex);
  for (const auto& [prefix, factory] : s.by_prefix)
    if (model.starts_with(prefix)) return factory;
  return {};
}

}  // namespace fmloc
