// The bad-input suite: tests/bad_inputs/cases.json lists malformed robots (JSON and
// URDF), cases, references, gain sets, options of every subcommand and unwritable outputs. Each
// entry is a base file from data/ (or none) with mutations (JSON pointers set or removed, a text
// replacement, or a raw text), the command line, and what must come back: the exit code, the
// substrings the message must hold (the file, the field or option, the reason), a message of at
// most three lines that fit a screen, and nothing written.
#include <filesystem>
#include <fstream>
#include <set>

#include <gtest/gtest.h>

#include "rcgain/case.hpp"
#include "rcgain/gainset.hpp"
#include "rcgain/io.hpp"
#include "test_util.hpp"

namespace rcgain {
namespace {

namespace fs = std::filesystem;

struct BadInput {
  nlohmann::json entry;
  std::string label() const { return entry["family"].get<std::string>() + ": " + entry["name"].get<std::string>(); }
};

std::vector<BadInput> load_table() {
  const nlohmann::json t = nlohmann::json::parse(read_file(std::string(RCGAIN_SOURCE_DIR) + "/tests/bad_inputs/cases.json"));
  std::vector<BadInput> out;
  for (const auto& e : t) out.push_back({e});
  return out;
}

std::string substitute(std::string s, const std::map<std::string, std::string>& vars) {
  for (const auto& [k, v] : vars)
    for (std::size_t p = s.find(k); p != std::string::npos; p = s.find(k, p + v.size())) s.replace(p, k.size(), v);
  // <<FF>>: a raw byte (invalid UTF-8 on purpose)
  for (std::size_t p = s.find("<<"); p != std::string::npos; p = s.find("<<", p + 1))
    if (p + 6 <= s.size() && s.compare(p + 4, 2, ">>") == 0)
      s.replace(p, 6, 1, static_cast<char>(std::stoi(s.substr(p + 2, 2), nullptr, 16)));
  return s;
}

/// The base document of an entry, relative file names made absolute (it is written elsewhere).
std::string base_text(const std::string& base) {
  if (base == "gainset:puma560") {
    const std::string case_file = test::data_path("cases/puma560.json");
    const Case c = load_case(case_file);
    nlohmann::json j = {{"case", case_file},
                        {"gains", gains_json(c.gains)},
                        {"certificate", {{"inputs", {{"sha256", c.sha256}}}, {"certified", true}, {"gamma", 0.1}}}};
    return j.dump(2);
  }
  std::string text = read_file(test::data_path(base));
  if (base.rfind("cases/", 0) == 0) {
    nlohmann::json j = nlohmann::json::parse(text);
    j["robot"] = resolve_path(test::data_path(base), j["robot"].get<std::string>());
    if (j["reference"].is_string()) j["reference"] = resolve_path(test::data_path(base), j["reference"].get<std::string>());
    if (j.contains("bounds")) j["bounds"] = resolve_path(test::data_path(base), j["bounds"].get<std::string>());
    text = j.dump(2);
  }
  return text;
}

class BadInputs : public ::testing::TestWithParam<BadInput> {};

TEST_P(BadInputs, RefusedWithFileFieldReasonAndNothingWritten) {
  const nlohmann::json& e = GetParam().entry;
  const fs::path dir = test::private_temp("bad_" + std::to_string(std::hash<std::string>{}(GetParam().label()) % 1000000));
  const fs::path logs = dir.string() + "_logs";
  fs::remove_all(dir);
  fs::create_directories(dir);
  fs::create_directories(logs);
  std::map<std::string, std::string> vars{{"{dir}", dir.string()}, {"{out}", (dir / "out.json").string()},
                                          {"{data}", std::string(RCGAIN_DATA_DIR)}};
  std::set<std::string> inputs;
  if (!e["base"].is_null()) {
    const std::string base = e["base"];
    std::string text;
    if (e.contains("raw")) {
      text = substitute(e["raw"].get<std::string>(), vars);
    } else {
      text = base_text(base);
      if (e.contains("set") || e.contains("remove")) {
        nlohmann::json j = nlohmann::json::parse(text);
        if (e.contains("remove"))
          for (const auto& p : e["remove"]) {
            const nlohmann::json::json_pointer ptr(p.get<std::string>());
            j[ptr.parent_pointer()].erase(ptr.back());
          }
        if (e.contains("set"))
          for (const auto& [p, v] : e["set"].items()) j[nlohmann::json::json_pointer(p)] = v;
        text = j.dump(2);
      }
      if (e.contains("replace")) {
        const std::string from = substitute(e["replace"][0], vars), to = substitute(e["replace"][1], vars);
        const auto at = text.find(from);
        ASSERT_NE(at, std::string::npos) << "the table's replacement does not match the base: " << from;
        text.replace(at, from.size(), to);
      }
    }
    const std::string ext = base.find(".urdf") != std::string::npos ? ".urdf" : ".json";
    const fs::path file = dir / ("input" + ext);
    std::ofstream(file, std::ios::binary) << text;
    vars["{file}"] = file.string();
    inputs.insert(file.filename().string());
  }
  const test::CliRun r = test::rcgain_cli(substitute(e["args"].get<std::string>(), vars), logs);
  EXPECT_EQ(r.code, e["code"].get<int>()) << GetParam().label() << "\n" << r.err;
  for (const auto& want : e["expect"]) {
    const std::string w = substitute(want.get<std::string>(), vars);
    EXPECT_NE(r.err.find(w), std::string::npos) << GetParam().label() << ": the message lacks \"" << w << "\":\n" << r.err;
  }
  // one message, short, printable
  int lines = 0;
  std::size_t longest = 0, at = 0;
  for (std::size_t p = 0; p <= r.err.size(); ++p)
    if (p == r.err.size() || r.err[p] == '\n') {
      if (p > at) ++lines;
      longest = std::max(longest, p - at);
      at = p + 1;
    }
  EXPECT_LE(lines, 3) << GetParam().label() << "\n" << r.err;
  EXPECT_LE(longest, 600u) << GetParam().label();
  EXPECT_EQ(r.err.find("[json.exception"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find(".cpp"), std::string::npos) << r.err;  // no library's own source locations (urdfdom's)
  // nothing written: only the input file is in the directory
  for (const auto& f : fs::recursive_directory_iterator(dir))
    EXPECT_TRUE(inputs.count(f.path().filename().string())) << GetParam().label() << ": wrote " << f.path();
  fs::remove_all(dir);
  fs::remove_all(logs);
}

INSTANTIATE_TEST_SUITE_P(Table, BadInputs, ::testing::ValuesIn(load_table()),
                         [](const ::testing::TestParamInfo<BadInput>& p) {
  std::string s = p.param.entry["family"].get<std::string>() + "_" + p.param.entry["name"].get<std::string>();
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return s;
});

TEST(BadInputs, TheTableHoldsAtLeast150CasesAcrossEveryFamily) {
  std::map<std::string, int> by;
  for (const auto& b : load_table()) ++by[b.entry["family"].get<std::string>()];
  int total = 0;
  for (const auto& [f, k] : by) total += k;
  EXPECT_GE(total, 150);
  for (const char* f : {"robot-json", "urdf", "case", "case-simulation", "reference", "gainset", "options", "outputs"})
    EXPECT_GE(by[f], 8) << f;
}

}  // namespace
}  // namespace rcgain
