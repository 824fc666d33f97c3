#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "fmloc/metrics.hpp"
#include "fmloc/core.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

using test::error_of;

EvalQuery query(std::array<double, 3> position, std::string room, std::vector<int> ranked_references) {
  return {{position, std::move(room)}, std::move(ranked_references)};
}

// References: one in the kitchen, two in the office, none in the hallway.
const std::vector<EvalFrame> kReferences{
    {{0, 0, 0}, "kitchen"},
    {{10, 0, 0}, "office"},
    {{11, 0, 0}, "office"},
};

// Per query, by hand: error to the rank-1 reference, whether its room is right, R@N at 1 m.
const std::vector<EvalQuery> kQueries{
    query({10, 0, 0}, "office", {2}),  // 1 m (a hit at exactly the distance), right room
    query({0, 0, 0}, "kitchen", {0}),   // 0 m, right room
    query({0, 0, 0}, "kitchen", {1}),   // 10 m, wrong room
    query({0, 0, 0}, "kitchen", {}),    // refused
    query({10, 0, 0}, "", {1}),         // 0 m, no ground-truth room
    query({0, 5, 0}, "hallway", {}),    // refused: the hallway has no localized query
};

EvalResult fixture() { return evaluate(kQueries, kReferences); }

TEST(Evaluation, PerRoomRowsSortedByNameThenTheTotal) {
  const EvalResult result = fixture();
  ASSERT_EQ(result.rooms.size(), 3u);
  const RoomRow& hallway = result.rooms[0];
  const RoomRow& kitchen = result.rooms[1];
  const RoomRow& office = result.rooms[2];
  EXPECT_EQ(hallway.room, "hallway");
  EXPECT_EQ(kitchen.room, "kitchen");
  EXPECT_EQ(office.room, "office");

  EXPECT_EQ(kitchen.queries, 3);
  EXPECT_EQ(kitchen.localized, 2);
  EXPECT_EQ(kitchen.unlabelled, 0);
  EXPECT_DOUBLE_EQ(kitchen.mean_error_m, 5.0);
  EXPECT_DOUBLE_EQ(kitchen.median_error_m, 5.0);
  EXPECT_DOUBLE_EQ(kitchen.room_detection_pct, 100.0 / 3);  // the wrong room and the refusal count as wrong
  EXPECT_EQ(kitchen.recall_pct, std::vector<double>(3, 100.0 / 3));

  EXPECT_EQ(office.queries, 1);
  EXPECT_DOUBLE_EQ(office.mean_error_m, 1.0);
  EXPECT_DOUBLE_EQ(office.room_detection_pct, 100.0);
  EXPECT_EQ(office.recall_pct, std::vector<double>(3, 100.0));

  const RoomRow& total = result.total;
  EXPECT_EQ(total.room, "total");
  EXPECT_EQ(total.queries, 6);
  EXPECT_EQ(total.localized, 4);
  EXPECT_EQ(total.unlabelled, 1);
  EXPECT_DOUBLE_EQ(total.mean_error_m, 11.0 / 4);   // 1, 0, 10, 0
  EXPECT_DOUBLE_EQ(total.median_error_m, 0.5);      // between 0 and 1
  EXPECT_DOUBLE_EQ(total.room_detection_pct, 40.0);  // 2 right of the 5 labelled queries
  EXPECT_EQ(total.recall_pct, std::vector<double>(3, 50.0));  // office, kitchen 0 m, unlabelled 0 m
}

TEST(Evaluation, RoomWithOnlyRefusedQueriesHasNoError) {
  const EvalResult result = fixture();
  const RoomRow& hallway = result.rooms[0];
  EXPECT_EQ(hallway.queries, 1);
  EXPECT_EQ(hallway.localized, 0);
  EXPECT_TRUE(std::isnan(hallway.mean_error_m));
  EXPECT_TRUE(std::isnan(hallway.median_error_m));
  EXPECT_DOUBLE_EQ(hallway.room_detection_pct, 0.0);
  EXPECT_EQ(hallway.recall_pct, std::vector<double>(3, 0.0));
}

TEST(Evaluation, QueriesWithoutGroundTruthRoomAreLeftOutOfTheDetectionRate) {
  const std::vector<EvalQuery> queries{query({0, 0, 0}, "", {0}), query({0, 0, 3}, "", {1})};
  const EvalResult result = evaluate(queries, kReferences);
  EXPECT_TRUE(result.rooms.empty());
  EXPECT_EQ(result.total.queries, 2);
  EXPECT_EQ(result.total.unlabelled, 2);
  EXPECT_TRUE(std::isnan(result.total.room_detection_pct));
  EXPECT_DOUBLE_EQ(result.total.mean_error_m, (0.0 + std::hypot(10.0, 3.0)) / 2);
  EXPECT_EQ(result.total.recall_pct, std::vector<double>(3, 50.0));
}

TEST(Evaluation, RecallCountsTheFirstHitAtItsRank) {
  const std::vector<EvalFrame> references{{{5, 0, 0}, "a"}, {{0, 5, 0}, "a"}, {{0, 0, 0.5}, "a"}};
  const std::vector<EvalQuery> queries{
      query({0, 0, 0}, "a", {0, 1, 2}),  // the only reference within 1 m is at rank 3
      query({0, 0, 0}, "a", {1}),        // a ranking shorter than N without a hit is a miss
  };
  const EvalResult result = evaluate(queries, references, {.recall_distance_m = 1.0, .recall_ns = {1, 2, 3, 5}});
  EXPECT_EQ(result.total.recall_pct, (std::vector<double>{0, 0, 50, 50}));
  EXPECT_EQ(evaluate(queries, references, {.recall_distance_m = 5.0, .recall_ns = {1}}).total.recall_pct,
            std::vector<double>{100});
}

TEST(Evaluation, NoQueriesGiveAnUndefinedTotal) {
  const EvalResult result = evaluate({}, kReferences);
  EXPECT_TRUE(result.rooms.empty());
  EXPECT_EQ(result.total.queries, 0);
  EXPECT_TRUE(std::isnan(result.total.mean_error_m));
  EXPECT_TRUE(std::isnan(result.total.room_detection_pct));
  EXPECT_TRUE(std::isnan(result.total.recall_pct[0]));
}

TEST(Evaluation, RejectsBadInput) {
  const std::vector<EvalQuery> out_of_range{query({0, 0, 0}, "a", {0}), query({0, 0, 0}, "a", {1, 3})};
  EXPECT_EQ(error_of([&] { evaluate(out_of_range, kReferences); }),
            "evaluate: query 1 ranks reference 3, but there are 3 references");
  const std::vector<EvalQuery> negative{query({0, 0, 0}, "a", {-1})};
  EXPECT_EQ(error_of([&] { evaluate(negative, kReferences); }),
            "evaluate: query 0 ranks reference -1, but there are 3 references");
  const std::vector<EvalQuery> not_finite{query({0, NAN, 0}, "a", {0})};
  EXPECT_EQ(error_of([&] { evaluate(not_finite, kReferences); }), "evaluate: query 0 has a non-finite position");
  EXPECT_EQ(error_of([&] { evaluate(kQueries, kReferences, {.recall_ns = {1, 0}}); }),
            "evaluate: Recall@N needs N >= 1, not 0");
  EXPECT_EQ(error_of([&] { evaluate(kQueries, kReferences, {.recall_distance_m = -1}); }),
            "evaluate: the recall distance must be a finite number of metres >= 0, not -1");
}

TEST(EvaluationReport, MarkdownTable) {
  EXPECT_EQ(to_markdown(fixture(), "Dataset 1"),
            "### Dataset 1\n"
            "\n"
            "| room | queries | localized | mean error [m] | median error [m] | room detection [%] | R@1 | R@5 | R@10 |\n"
            "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n"
            "| hallway | 1 | 0 | - | - | 0.0 | 0.0 | 0.0 | 0.0 |\n"
            "| kitchen | 3 | 2 | 5.00 | 5.00 | 33.3 | 33.3 | 33.3 | 33.3 |\n"
            "| office | 1 | 1 | 1.00 | 1.00 | 100.0 | 100.0 | 100.0 | 100.0 |\n"
            "| total | 6 | 4 | 2.75 | 0.50 | 40.0 | 50.0 | 50.0 | 50.0 |\n"
            "\n"
            "R@N: % of queries with one of their first N matches within 1.00 m.\n"
            "\n"
            "Queries without a ground-truth room, left out of the room detection rate: 1.\n");
}

TEST(EvaluationReport, MarkdownEscapesRoomNames) {
  const std::vector<EvalQuery> queries{query({0, 0, 0}, "a|b\nc", {0})};
  const std::string markdown = to_markdown(evaluate(queries, kReferences, {.recall_ns = {}}), "");
  EXPECT_EQ(markdown,
            "| room | queries | localized | mean error [m] | median error [m] | room detection [%] |\n"
            "| --- | ---: | ---: | ---: | ---: | ---: |\n"
            "| a\\|b c | 1 | 1 | 0.00 | 0.00 | 0.0 |\n"
            "| total | 1 | 1 | 0.00 | 0.00 | 0.0 |\n");
}

// Splits CSV text into records of fields, undoing RFC 4180 quoting.
std::vector<std::vector<std::string>> parse_csv(const std::string& text) {
  std::vector<std::vector<std::string>> records;
  std::vector<std::string> record;
  std::string field;
  bool quoted = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c != '"') field += c;
      else if (i + 1 < text.size() && text[i + 1] == '"') field += text[++i];
      else quoted = false;
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',' || c == '\n') {
      record.push_back(std::move(field));
      field.clear();
      if (c == '\n') {
        records.push_back(std::move(record));
        record.clear();
      }
    } else {
      field += c;
    }
  }
  EXPECT_TRUE(field.empty() && record.empty()) << "the CSV does not end with a line break";
  return records;
}

TEST(EvaluationReport, CsvReadsBackAtFullPrecision) {
  const EvalResult result = fixture();
  const auto records = parse_csv(to_csv(result));
  ASSERT_EQ(records.size(), 5u);
  EXPECT_EQ(records[0], (std::vector<std::string>{"room", "queries", "localized", "unlabelled", "mean_error_m",
                                                  "median_error_m", "room_detection_pct", "recall_at_1_pct",
                                                  "recall_at_5_pct", "recall_at_10_pct"}));
  for (const auto& record : records) EXPECT_EQ(record.size(), records[0].size());
  EXPECT_EQ(records[1], (std::vector<std::string>{"hallway", "1", "0", "0", "", "", "0", "0", "0", "0"}));
  EXPECT_EQ(records[2][0], "kitchen");
  EXPECT_EQ(std::stod(records[2][6]), result.rooms[1].room_detection_pct);
  EXPECT_EQ(records[4], (std::vector<std::string>{"total", "6", "4", "1", "2.75", "0.5", "40", "50", "50", "50"}));
}

TEST(EvaluationReport, CsvQuotesRoomNames) {
  const std::vector<EvalQuery> queries{query({0, 0, 0}, "lab, \"west\"", {0})};
  const auto records = parse_csv(to_csv(evaluate(queries, kReferences, {.recall_ns = {1}})));
  ASSERT_EQ(records.size(), 3u);
  EXPECT_EQ(records[1], (std::vector<std::string>{"lab, \"west\"", "1", "1", "0", "0", "0", "0", "100"}));
}

TEST(EvaluationReport, JsonRoundTripsWithNullForUndefined) {
  const EvalResult result = fixture();
  const auto json = nlohmann::json::parse(to_json(result));
  EXPECT_EQ(json["options"]["recall_distance_m"].get<double>(), 1.0);
  EXPECT_EQ(json["options"]["recall_ns"].get<std::vector<int>>(), (std::vector<int>{1, 5, 10}));
  const auto& rows = json["rows"];
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[0]["room"], "hallway");
  EXPECT_TRUE(rows[0]["mean_error_m"].is_null());
  EXPECT_TRUE(rows[0]["median_error_m"].is_null());
  EXPECT_EQ(rows[0]["room_detection_pct"].get<double>(), 0.0);
  EXPECT_EQ(rows[1]["room_detection_pct"].get<double>(), result.rooms[1].room_detection_pct);
  EXPECT_EQ(rows[1]["recall_pct"].get<std::vector<double>>(), result.rooms[1].recall_pct);
  const auto& total = rows[3];
  EXPECT_EQ(total["room"], "total");
  EXPECT_EQ(total["queries"], 6);
  EXPECT_EQ(total["localized"], 4);
  EXPECT_EQ(total["unlabelled"], 1);
  EXPECT_EQ(total["mean_error_m"].get<double>(), 2.75);
  EXPECT_EQ(total["median_error_m"].get<double>(), 0.5);

  const std::vector<EvalQuery> unlabelled{query({0, 0, 0}, "", {})};
  EXPECT_TRUE(nlohmann::json::parse(to_json(evaluate(unlabelled, kReferences)))["rows"][0]["room_detection_pct"]
                  .is_null());
}

TEST(EvaluationReport, ComparisonHasAColumnPairPerRoomAndBoldsTheBest) {
  // A second method that always answers the kitchen reference.
  std::vector<EvalQuery> kitchen_always = kQueries;
  for (EvalQuery& query : kitchen_always) query.ranked_references = {0};
  const std::vector<std::pair<std::string, EvalResult>> methods{
      {"FM-Loc", fixture()}, {"kitchen", evaluate(kitchen_always, kReferences)}};
  EXPECT_EQ(comparison_markdown(methods),
            "| method | hallway mean error [m] | hallway room detection [%] | kitchen mean error [m] | "
            "kitchen room detection [%] | office mean error [m] | office room detection [%] | "
            "total mean error [m] | total room detection [%] |\n"
            "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n"
            "| FM-Loc | - | **0.0** | 5.00 | 33.3 | **1.00** | **100.0** | **2.75** | 40.0 |\n"
            "| kitchen | **5.00** | **0.0** | **0.00** | **100.0** | 10.00 | 0.0 | 4.17 | **60.0** |\n");
}

TEST(EvaluationReport, ComparisonMarksRoomsAMethodNeverSaw) {
  const std::vector<EvalQuery> in_a{query({0, 0, 0}, "a", {0})};
  const std::vector<EvalQuery> in_b{query({0, 0, 2}, "b", {0})};
  const std::vector<std::pair<std::string, EvalResult>> methods{{"A", evaluate(in_a, kReferences)},
                                                                {"B", evaluate(in_b, kReferences)}};
  EXPECT_EQ(comparison_markdown(methods),
            "| method | a mean error [m] | a room detection [%] | b mean error [m] | b room detection [%] | "
            "total mean error [m] | total room detection [%] |\n"
            "| --- | ---: | ---: | ---: | ---: | ---: | ---: |\n"
            "| A | **0.00** | **0.0** | - | - | **0.00** | **0.0** |\n"
            "| B | - | - | **2.00** | **0.0** | 2.00 | **0.0** |\n");
  const std::vector<std::pair<std::string, EvalResult>> alone{methods[0]};
  EXPECT_EQ(comparison_markdown(alone),
            "| method | a mean error [m] | a room detection [%] | total mean error [m] | total room detection [%] |\n"
            "| --- | ---: | ---: | ---: | ---: |\n"
            "| A | 0.00 | 0.0 | 0.00 | 0.0 |\n");
}

}  // namespace
}  // namespace fmloc
