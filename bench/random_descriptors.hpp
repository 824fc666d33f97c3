#pragma once
// The benchmarks' random maps: CLIP-like descriptors of kLabels labels and a table of kRooms
// random room embeddings, as a map of 100,000 references would hold them.
#include <random>
#include <string>
#include <vector>

#include "descriptor/descriptor.hpp"
#include "match/matcher.hpp"

namespace fmloc::bench {

inline constexpr int kLabels = 100;
inline constexpr int kRooms = 20;
inline constexpr int kRoomDimension = 512;  // the size of the random room embeddings
inline constexpr float kClipScale = 100.0f;

// Random cosines around 0.2 for every label, their softmax's top 5, and a random room.
inline Descriptor random_descriptor(std::mt19937& random) {
  std::normal_distribution<float> cosine(0.2f, 0.03f);
  std::vector<float> cosines(kLabels);
  for (float& c : cosines) c = cosine(random);
  return {top_k(label_scores(cosines, kClipScale), 5), std::uniform_int_distribution<int>(0, kRooms - 1)(random)};
}

// kRooms rooms named "room N" with Gaussian embeddings.
inline RoomTable random_rooms(std::mt19937& random) {
  RoomTable rooms;
  std::normal_distribution<float> component;
  for (int room = 0; room < kRooms; ++room) {
    std::vector<float> embedding(kRoomDimension);
    for (float& value : embedding) value = component(random);
    rooms.add("room " + std::to_string(room), std::move(embedding));
  }
  return rooms;
}

}  // namespace fmloc::bench
