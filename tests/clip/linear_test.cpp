#include "clip/linear.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "clip/clip_weights.hpp"
#include "io/huge_page_arena.hpp"

namespace fmloc {
namespace {

// x · Wᵀ + b in double, as the reference for every epilogue.
std::vector<double> reference_product(const std::vector<float>& x, int rows, const Linear& layer) {
  std::vector<double> y(static_cast<std::size_t>(rows) * layer.out);
  for (int r = 0; r < rows; ++r)
    for (int o = 0; o < layer.out; ++o) {
      double sum = layer.bias.empty() ? 0.0 : layer.bias[o];
      for (int i = 0; i < layer.in; ++i) sum += double(x[r * layer.in + i]) * layer.weight[o * layer.in + i];
      y[r * layer.out + o] = sum;
    }
  return y;
}

Linear random_layer(int in, int out, bool bias, std::mt19937& rng) {
  std::normal_distribution<float> normal(0.0f, 1.0f);
  Linear layer{in, out, std::vector<float>(static_cast<std::size_t>(in) * out), {}};
  for (auto& w : layer.weight) w = normal(rng) / std::sqrt(float(in));
  if (bias) layer.bias.assign(out, 0.0f);
  for (auto& b : layer.bias) b = normal(rng);
  return layer;
}

TEST(LinearKernel, EveryEpilogueMatchesItsDefinition) {
  std::mt19937 rng(3);
  std::normal_distribution<float> normal(0.0f, 1.5f);
  struct Case {
    Epilogue epilogue;
    Activation activation;
    double (*f)(double product, double before);
  } cases[] = {
      {Epilogue::Store, Activation::QuickGelu, [](double p, double) { return p; }},
      {Epilogue::Accumulate, Activation::QuickGelu, [](double p, double y) { return y + p; }},
      {Epilogue::Activate, Activation::QuickGelu, [](double p, double) { return p / (1 + std::exp(-1.702 * p)); }},
      {Epilogue::Activate, Activation::Gelu, [](double p, double) { return 0.5 * p * (1 + std::erf(p / std::sqrt(2.0))); }},
      {Epilogue::Activate, Activation::GeluTanh,
       [](double p, double) { return 0.5 * p * (1 + std::tanh(0.7978845608028654 * (p + 0.044715 * p * p * p))); }},
  };
  const auto arena = std::make_shared<HugePageArena>();
  for (const auto& c : cases)
    for (int rows : {1, 7, 50}) {
      // 1024 outputs: rows of 4 KiB, which without brgemm (ONEDNN_MAX_CPU_ISA=avx2) are packed
      // transposed.
      const Linear layer = random_layer(48, rows == 50 ? 1024 : 80, rows != 7, rng);
      std::vector<float> x(static_cast<std::size_t>(rows) * layer.in), y(static_cast<std::size_t>(rows) * layer.out);
      for (auto& v : x) v = normal(rng);
      for (auto& v : y) v = normal(rng);
      const std::vector<float> before = y;
      const std::vector<double> product = reference_product(x, rows, layer);
      LinearKernel(layer, arena, c.epilogue, c.activation).run(x.data(), rows, y.data());
      for (std::size_t i = 0; i < y.size(); ++i)
        ASSERT_NEAR(y[i], c.f(product[i], before[i]), 1e-5 * (1 + std::abs(product[i])))
            << "epilogue " << int(c.epilogue) << " activation " << activation_name(c.activation) << " rows " << rows;
    }
}

TEST(LinearKernel, ZeroRowsIsANoOp) {
  std::mt19937 rng(1);
  const Linear layer = random_layer(4, 4, true, rng);
  std::vector<float> x(4, 1.0f), y(4, 42.0f);
  for (const Epilogue epilogue : {Epilogue::Store, Epilogue::Accumulate, Epilogue::Activate}) {
    LinearKernel(layer, std::make_shared<HugePageArena>(), epilogue).run(x.data(), 0, y.data());
    EXPECT_EQ(y, std::vector<float>(4, 42.0f));
  }
}

TEST(LinearKernel, KeepsItsPackedWeightsAlive) {
  std::mt19937 rng(5);
  Linear layer = random_layer(64, 96, true, rng);
  const std::vector<double> product = reference_product(std::vector<float>(64, 0.5f), 1, layer);
  auto arena = std::make_shared<HugePageArena>();
  const LinearKernel kernel(layer, arena, Epilogue::Store);
  arena.reset();         // the kernel's share of the arena remains
  layer.weight.clear();  // and it reads only its packed copy
  std::vector<float> x(64, 0.5f), y(96);
  kernel.run(x.data(), 1, y.data());
  for (int o = 0; o < 96; ++o) ASSERT_NEAR(y[o], product[o], 1e-5 * (1 + std::abs(product[o])));
}

}  // namespace
}  // namespace fmloc
