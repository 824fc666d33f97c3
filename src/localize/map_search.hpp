#pragma once
// Ranking a map's frames and rooms by how well each frame's image matches a text: the pure part of
// Map::search / Localizer::search, on a score per frame (the api layer computes those from CLIP).
#include <span>
#include <string>
#include <vector>

namespace fmloc {

struct ScoredFrame {
  int frame;  // index into the map's frames
  double score;
};

// The `top` best frames, best first; equal scores in map order.
std::vector<ScoredFrame> rank_frames(std::span<const float> scores, int top);

struct ScoredRoom {
  std::string room;
  double score;                    // the mean of its best frames' scores
  std::vector<ScoredFrame> best;   // those frames, best first
};

// The `top` best rooms, best first (equal scores by name): each room scored by the mean of its best
// `best_k` frames' scores (all of them where it has fewer). rooms[f] is frame f's room; frames of
// room "" count for none.
std::vector<ScoredRoom> rank_rooms(std::span<const float> scores, std::span<const std::string> rooms, int best_k,
                                   int top);

// Rank fusion of two scores of the same frames: the mean of each frame's percentile under a and
// under b (1 for the best frame, 1/n for the worst; ties share the better one), so that scores
// on different scales (cosines, softmax probabilities) weigh alike.
std::vector<float> fused_ranks(std::span<const float> a, std::span<const float> b);

}  // namespace fmloc
