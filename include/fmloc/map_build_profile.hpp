#pragma once
// Where the time of a map build went (fmloc::build_map, `fmloc map build --profile`).
#include "fmloc/export.hpp"
namespace fmloc {

// Seconds of wall time. The images are decoded, preprocessed and given local features on a
// prefetch thread while the encoder runs the batch before, so those three overlap encode_s and the
// stages add up to more than total_s; wait_s is the time the encoder waited for that thread.
struct FMLOC_API MapBuildProfile {
  double model_load_s = 0;      // loading the model, and hashing its files for its identity
  double setup_s = 0;           // reading the sequence, opening the map, storing its frames
  double hashing_s = 0;         // the SHA-256 of every image, which the map records
  double label_encoding_s = 0;  // the object labels and the room vocabulary (a new map only)
  double decode_s = 0;          // prefetch thread: JPEG / PNG decoding
  double preprocess_s = 0;      // prefetch thread: resize, crop, normalise
  double local_features_s = 0;  // prefetch thread: ORB keypoints
  double encode_s = 0;          // the image encoder
  double describe_s = 0;        // label cosines, room proposals and their grounding
  double wait_s = 0;            // the encoder waiting for the prefetch thread
  double writing_s = 0;         // storing each batch in the map
  double total_s = 0;           // the whole build, model load included
  // The steady state: the batches, after model load and label encoding.
  int steady_frames = 0;        // frames described or given local features by the batches
  double steady_s = 0;
  double steady_images_per_s() const { return steady_s > 0 ? steady_frames / steady_s : 0; }
};

}  // namespace fmloc
