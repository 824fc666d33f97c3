#pragma once
// Stage timing of the forward pass into a ClipProfile, when one is attached: each stage runs
// synchronously (oneDNN waits, OpenMP joins), so its wall time is the stage's cost.
#include <chrono>
#include <string>

#include "fmloc/clip.hpp"

namespace fmloc {

// Where a pass records its stages: the attached profile (or nullptr) and the tower's name.
struct ProfileSink {
  ClipProfile* profile = nullptr;
  const char* tower = "";
};

// A stage's name, spelled out only when a profile records it (the forward pass builds no strings):
// "layer norm", or a dense layer with its GEMM shape, "qkv 50x2304x768" (rows x outputs x inputs).
struct Stage {
  Stage(const char* name) : name(name) {}  // NOLINT: a literal names a stage
  Stage(const char* layer, int rows, int out, int in) : name(layer), rows(rows), out(out), in(in) {}
  std::string text() const;

  const char* name;
  int rows = 0, out = 0, in = 0;  // 0: not a GEMM
};

inline Stage gemm_stage(const char* layer, int rows, int out, int in) { return {layer, rows, out, in}; }

template <typename F>
void timed(const ProfileSink& sink, const Stage& stage, double flops, double bytes, F&& run) {
  if (!sink.profile) {
    run();
    return;
  }
  const auto start = std::chrono::steady_clock::now();
  run();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  sink.profile->add(std::string(sink.tower) + " " + stage.text(), seconds, flops, bytes);
}

}  // namespace fmloc
