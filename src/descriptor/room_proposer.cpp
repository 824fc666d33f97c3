#include "descriptor/room_proposer.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <numeric>

#include "descriptor/scene_encoder.hpp"
#include "fmloc/core.hpp"

namespace fmloc {

std::string fill_room_prompt(std::string_view prompt_template, std::span<const std::string> object_labels) {
  std::string out;
  bool names_objects = false;
  for (std::size_t i = 0; i < prompt_template.size();) {
    const std::size_t open = prompt_template.find('{', i);
    const std::size_t close = open == std::string_view::npos ? open : prompt_template.find('}', open);
    if (close == std::string_view::npos) {
      out += prompt_template.substr(i);
      break;
    }
    out += prompt_template.substr(i, open - i);
    const std::string_view name = prompt_template.substr(open + 1, close - open - 1);
    if (name == "objects") {
      for (std::size_t l = 0; l < object_labels.size(); ++l) out += (l ? ", " : "") + object_labels[l];
    } else if (name.size() == 2 && name[0] == 'l' && name[1] >= '1' && name[1] <= '9') {
      const std::size_t l = name[1] - '1';
      if (l >= object_labels.size())
        throw Error(fmt::format("room prompt \"{}\": {{{}}} asks for object {}, but an image has only {} (the top-k)",
                                prompt_template, name, l + 1, object_labels.size()));
      out += object_labels[l];
    } else {
      out += prompt_template.substr(open, close - open + 1);  // not ours: kept as written
      i = close + 1;
      continue;
    }
    names_objects = true;
    i = close + 1;
  }
  if (!names_objects)
    throw Error(fmt::format("room prompt \"{}\" names no objects: use {{l1}} ... {{l9}} or {{objects}}", prompt_template));
  return out;
}

VocabularyRoomProposer::VocabularyRoomProposer(std::vector<std::string> vocabulary, Matrix vocabulary_embeddings,
                                               Matrix label_embeddings, int candidates, const std::string& source)
    : vocabulary_(std::move(vocabulary)), candidates_(candidates) {
  if (vocabulary_.empty()) throw Error(fmt::format("room vocabulary {}: no room labels", source));
  if (vocabulary_embeddings.rows != static_cast<int>(vocabulary_.size()))
    throw Error(fmt::format("room vocabulary {}: {} labels but {} embeddings", source, vocabulary_.size(),
                            vocabulary_embeddings.rows));
  if (candidates_ < 1) throw Error(fmt::format("room candidates must be at least 1, not {}", candidates_));
  room_label_dots_ = cosines(vocabulary_embeddings, label_embeddings);
}

std::string vocabulary_proposer_identity(std::size_t vocabulary_size, int candidates) {
  return fmt::format("built-in: {} room labels ranked by text-embedding match to the objects, top {}", vocabulary_size,
                     candidates);
}

std::vector<std::vector<std::string>> VocabularyRoomProposer::propose(std::span<const RoomRequest> requests) {
  std::vector<std::vector<std::string>> out;
  out.reserve(requests.size());
  std::vector<double> match(vocabulary_.size());
  std::vector<int> order(vocabulary_.size());
  for (const RoomRequest& request : requests) {
    for (std::size_t r = 0; r < vocabulary_.size(); ++r) {
      match[r] = 0;
      for (const ObjectScore& object : request.objects) {
        if (object.label < 0 || object.label >= room_label_dots_.cols)
          throw Error(fmt::format("room proposer: object label {} is not one of the {} labels", object.label,
                                  room_label_dots_.cols));
        match[r] += double(object.score) * room_label_dots_.row(static_cast<int>(r))[object.label];
      }
    }
    std::iota(order.begin(), order.end(), 0);
    const int n = std::min<int>(candidates_, static_cast<int>(order.size()));
    std::ranges::partial_sort(order, order.begin() + n,
                              [&](int a, int b) { return match[a] > match[b] || (match[a] == match[b] && a < b); });
    std::vector<std::string>& candidates = out.emplace_back();
    for (int i = 0; i < n; ++i) candidates.push_back(vocabulary_[order[i]]);
  }
  return out;
}

}  // namespace fmloc
