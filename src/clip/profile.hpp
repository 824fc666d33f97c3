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

// "qkv 50x2304x768": a dense layer's stage name with its GEMM shape, rows x outputs x inputs.
std::string gemm_stage(const char* layer, int rows, int out, int in);

template <typename F>
void timed(const ProfileSink& sink, const std::string& stage, double flops, double bytes, F&& run) {
  if (!sink.profile) {
    run();
    return;
  }
  const auto start = std::chrono::steady_clock::now();
  run();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  sink.profile->add(std::string(sink.tower) + " " + stage, seconds, flops, bytes);
}

}  // namespace fmloc
