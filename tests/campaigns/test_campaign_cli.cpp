// uvs campaign end to end (issue 17): the same rows however the runs are spread (threads, MPI
// ranks, shards merged), a worst run reproduced alone, a resume after SIGKILL, and input
// errors before any run. Small campaigns (at most 30 runs of ~50 ms) keep it within CI.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "tests/common/files.hpp"
#include "tests/common/uvs_command.hpp"

namespace uvs {
namespace {

namespace fs = std::filesystem;

// thesis-sim2 (80 s; about 50 ms a run without the trajectory): with these perturbations
// some runs converge and some do not (checked below), so the rows exercise both branches of
// every column.
const std::string kCampaign =
    "campaign --preset thesis-sim2 --runs 9 --seed 3 --perturb-intrinsics 20 "
    "--perturb-rotation 15 --vary 'gains.K1=relative(50)'";

std::vector<std::string> SplitLine(const std::string& line) {
  std::vector<std::string> f;
  std::stringstream ss(line);
  for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
  if (!line.empty() && line.back() == ',') f.push_back("");
  return f;
}

// runs.csv sorted by run, wall_time_s (the one column allowed to differ) blanked.
std::vector<std::string> Rows(const std::string& dir) {
  std::stringstream in(Slurp(dir + "/runs.csv"));
  std::string header;
  std::getline(in, header);
  const std::vector<std::string> cols = SplitLine(header);
  const auto wall = std::find(cols.begin(), cols.end(), "wall_time_s") - cols.begin();
  std::vector<std::pair<long, std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> f = SplitLine(line);
    EXPECT_EQ(f.size(), cols.size()) << line;
    if (wall < static_cast<long>(f.size())) f[wall] = "";
    std::string joined;
    for (const std::string& x : f) joined += x + ",";
    rows.push_back({std::stol(f[0]), joined});
  }
  std::sort(rows.begin(), rows.end());
  std::vector<std::string> out = {header};
  for (const auto& r : rows) out.push_back(r.second);
  return out;
}

nlohmann::json Numbers(const std::string& dir) {
  nlohmann::json j = nlohmann::json::parse(Slurp(dir + "/campaign.json"));
  j.erase("wall_time_s");
  j.erase("runs_per_second");
  for (auto& w : j["worst"]) w["row"].erase("wall_time_s");
  return j;
}

class CampaignCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(TempDir("uvs_campaign_"));
    const CommandResult r = RunUvs(kCampaign + " --threads 1 -o " + *dir_ + "/t1");
    ASSERT_EQ(r.code, 0) << r.err;
  }
  static std::string Dir() { return *dir_; }
  static std::string* dir_;
};
std::string* CampaignCli::dir_ = nullptr;

TEST_F(CampaignCli, RowsAndSummaryAreWhatTheIssueLists) {
  const std::vector<std::string> rows = Rows(Dir() + "/t1");
  ASSERT_EQ(rows.size(), 10u);
  for (const char* c : {"run", "gains.K1", "estimate.au", "estimate.R.angle_deg", "estimate_intrinsics_error",
                        "estimate_rotation_deg", "status", "converged", "final_error_px", "convergence_time_s",
                        "max_tau1", "max_tau2", "theta_angle_deg", "final_reprojection_px", "diagnosis", "verify", "wall_time_s"})
    EXPECT_NE(rows[0].find(c), std::string::npos) << c;
  const nlohmann::json j = nlohmann::json::parse(Slurp(Dir() + "/t1/campaign.json"));
  EXPECT_EQ(j["runs"], 9);
  const int converged = j["converged"];
  EXPECT_GT(converged, 0) << "the durations should leave both outcomes";
  EXPECT_LT(converged, 9) << "the durations should leave both outcomes";
  EXPECT_LE(j["success_ci95"][0].get<double>(), j["success_rate"].get<double>());
  EXPECT_GE(j["success_ci95"][1].get<double>(), j["success_rate"].get<double>());
  EXPECT_LE(j["convergence_time_s"]["p05"].get<double>(), j["convergence_time_s"]["p50"].get<double>());
  EXPECT_LE(j["convergence_time_s"]["p50"].get<double>(), j["convergence_time_s"]["p95"].get<double>());
  EXPECT_EQ(j["worst"].size(), 9u + converged);
  for (const auto& w : j["worst"]) EXPECT_TRUE(fs::exists(Dir() + "/t1/" + w["scenario"].get<std::string>()));
}

TEST_F(CampaignCli, SameRowsWithTwoThreadsMpiRanksAndMergedShards) {
  const std::string d = Dir();
  const CommandResult t2 = RunUvs(kCampaign + " --threads 2 -o " + d + "/t2");
  ASSERT_EQ(t2.code, 0) << t2.err;
  EXPECT_EQ(Rows(d + "/t1"), Rows(d + "/t2"));
  EXPECT_EQ(Numbers(d + "/t1"), Numbers(d + "/t2"));

  std::string shards;
  for (int i = 1; i <= 3; ++i) {
    const std::string s = d + "/s" + std::to_string(i);
    const CommandResult r = RunUvs(kCampaign + " --shard " + std::to_string(i) + "/3 -o " + s);
    ASSERT_EQ(r.code, 0) << r.err;
    shards = s + " " + shards;  // any order
  }
  const CommandResult m = RunUvs("campaign merge " + shards + "-o " + d + "/merged");
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_EQ(Rows(d + "/t1"), Rows(d + "/merged"));
  EXPECT_EQ(Numbers(d + "/t1"), Numbers(d + "/merged"));

#ifdef UVS_MPIEXEC
  // As root Open MPI needs --allow-run-as-root; two ranks on CI's two cores, --oversubscribe.
  const CommandResult mpi = RunUvs(kCampaign + " --threads 1 -o " + d + "/mpi", std::string(UVS_MPIEXEC) +
                                   " --allow-run-as-root --oversubscribe -np 2 ");
  ASSERT_EQ(mpi.code, 0) << mpi.err;
  EXPECT_NE(mpi.err.find("x 2 rank(s)"), std::string::npos) << mpi.err;
  EXPECT_EQ(Rows(d + "/t1"), Rows(d + "/mpi"));
  EXPECT_EQ(Numbers(d + "/t1"), Numbers(d + "/mpi"));
#else
  // Without MPI a process started as one of several ranks says so, before any run.
  const CommandResult mpi = RunUvs(kCampaign + " -o " + d + "/mpi", "OMPI_COMM_WORLD_SIZE=2 ");
  EXPECT_EQ(mpi.code, 2);
  EXPECT_NE(mpi.err.find("MPI is absent"), std::string::npos) << mpi.err;
  EXPECT_FALSE(fs::exists(d + "/mpi"));
#endif
}

TEST_F(CampaignCli, AWorstRunsScenarioSimulatesToItsFinalError) {
  const nlohmann::json j = nlohmann::json::parse(Slurp(Dir() + "/t1/campaign.json"));
  for (int k : {0, static_cast<int>(j["worst"].size()) - 1}) {
    const nlohmann::json& w = j["worst"][k];
    const std::string out = Dir() + "/alone" + std::to_string(k);
    const CommandResult r = RunUvs("simulate " + Dir() + "/t1/" + w["scenario"].get<std::string>() + " -o " + out);
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json s = nlohmann::json::parse(Slurp(out + "/summary.json"));
    // The same computation on the same scenario (17-digit TOML reads back exactly): equal.
    EXPECT_EQ(s["final_error_px"].get<double>(), std::stod(w["row"]["final_error_px"].get<std::string>()));
  }
}

TEST_F(CampaignCli, ResumeAfterSigkillGivesTheUninterruptedCampaign) {
  const std::string d = Dir() + "/killed";
  const std::string args = "campaign --preset thesis-sim2 --runs 30 --seed 3 --perturb-rotation 15";
  const std::string pidfile = Dir() + "/pid";
  ASSERT_EQ(std::system((UvsExe() + " " + args + " --threads 1 -o " + d + " >/dev/null 2>&1 & echo $! > " + pidfile).c_str()), 0);
  // Keyed on events, not delays: kill once 3 rows are in runs.csv (the process then has more to do).
  const auto t0 = std::chrono::steady_clock::now();
  auto rows_now = [&] {
    const std::string t = Slurp(d + "/runs.csv");
    return std::count(t.begin(), t.end(), '\n') - 1;
  };
  while (rows_now() < 3 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  const pid_t pid = std::stoi(Slurp(pidfile));
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  ASSERT_FALSE(fs::exists(d + "/campaign.json")) << "finished before the kill";
  const long before = rows_now();
  ASSERT_LT(before, 30);
  // A cut last line, as a kill in the middle of a write leaves it: dropped and made again.
  { std::ofstream(d + "/runs.csv", std::ios::app) << "29,0.1"; }
  const CommandResult r = RunUvs("campaign --resume " + d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find(std::to_string(30 - before) + " of 30 runs to make"), std::string::npos) << r.err;
  const CommandResult whole = RunUvs(args + " --threads 2 -o " + Dir() + "/whole");
  ASSERT_EQ(whole.code, 0) << whole.err;
  EXPECT_EQ(Rows(d), Rows(Dir() + "/whole"));
  EXPECT_EQ(Numbers(d), Numbers(Dir() + "/whole"));
}

TEST_F(CampaignCli, BadVaryIsAnInputErrorBeforeAnyRun) {
  const std::string base = "campaign --preset thesis-sim1 --set sim.duration=1 --runs 5 ";
  const std::pair<std::string, std::string> cases[] = {
      {"--vary 'gains.Kx=uniform(1,2)'", "Kx"},                 // an unknown key
      {"--vary 'gains.K1=gauss(1,2)'", "distribution"},         // an unknown distribution
      {"--vary 'gains.K1=uniform(2,1)'", "a < b"},               // a bad range
      {"--vary 'sim.duration=uniform(-2,-1)'", "sim.duration"},  // values the scenario cannot take
      {"--vary 'gains.K1=rotation(10)'", "3x3"},                 // a rotation of a number
      {"--vary 'estimate.nothing=relative(10)'", "estimate.nothing"},
      {"--shard 4/3", "--shard"},
  };
  for (const auto& [flags, says] : cases) {
    const std::string out = Dir() + "/bad";
    const CommandResult r = RunUvs(base + flags + " -o " + out);
    EXPECT_EQ(r.code, 2) << flags << "\n" << r.err;
    EXPECT_NE(r.err.find(says), std::string::npos) << flags << "\n" << r.err;
    EXPECT_FALSE(fs::exists(out)) << flags;
  }
}

TEST_F(CampaignCli, MergingShardsOfDifferentCampaignsIsAnInputError) {
  const std::string d = Dir() + "/mm";
  const std::string base = "campaign --preset thesis-sim1 --set sim.duration=1 --runs 4 --perturb-rotation 5 ";
  ASSERT_EQ(RunUvs(base + "--seed 1 --shard 1/2 -o " + d + "1").code, 0);
  ASSERT_EQ(RunUvs(base + "--seed 1 --shard 2/2 -o " + d + "2").code, 0);
  ASSERT_EQ(RunUvs(base + "--seed 2 --shard 2/2 -o " + d + "2b").code, 0);
  ASSERT_EQ(RunUvs(base + "--seed 1 --shard 1/3 -o " + d + "3").code, 0);
  const std::pair<std::string, std::string> cases[] = {
      {d + "1 " + d + "2b", "seed"},       // another seed
      {d + "1", "missing"},                // a shard missing
      {d + "1 " + d + "1 " + d + "2", "each shard once"},
      {d + "1 " + d + "3", "shard"},       // another K
  };
  for (const auto& [dirs, says] : cases) {
    const CommandResult r = RunUvs("campaign merge " + dirs + " -o " + d + "out");
    EXPECT_EQ(r.code, 2) << dirs << "\n" << r.err;
    EXPECT_NE(r.err.find(says), std::string::npos) << dirs << "\n" << r.err;
    EXPECT_FALSE(fs::exists(d + "out")) << dirs;
  }
  EXPECT_EQ(RunUvs("campaign merge " + d + "2 " + d + "1 -o " + d + "out").code, 0);
}

TEST_F(CampaignCli, OptionsFromTheScenariosCampaignTableFlagsWin) {
  const std::string file = Dir() + "/with_table.toml";
  std::ofstream(file) << Slurp(std::string(UVS_SOURCE_DIR) + "/scenarios/thesis-sim1.toml")
                      << "\n[campaign]\nruns = 3\nseed = 3\nperturb_rotation = 15.0\n"
                         "vary = [\"gains.K1=relative(50)\"]\n";
  const CommandResult r = RunUvs("campaign " + file + " --set sim.duration=1 --runs 2 -o " + Dir() + "/table");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::vector<std::string> rows = Rows(Dir() + "/table");
  EXPECT_EQ(rows.size(), 3u);  // --runs 2 wins over runs = 3
  EXPECT_NE(rows[0].find("gains.K1"), std::string::npos);
  EXPECT_NE(rows[0].find("estimate.R.angle_deg"), std::string::npos);
  std::ofstream(file, std::ios::app) << "threads = 0\n";  // out of range: the file and line are named
  const CommandResult bad = RunUvs("campaign " + file + " -o " + Dir() + "/table2");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("campaign.threads"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(Dir() + "/table2"));
}

TEST_F(CampaignCli, ReportShowsRatesPerValueTheTimeCdfAndAScatter) {
  const std::string out = Dir() + "/report";
  const CommandResult r = RunUvs("report " + Dir() + "/t1 -o " + out);
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string md = Slurp(out + "/summary.md");
  EXPECT_NE(md.find("success rate (95 % Wilson)"), std::string::npos) << md;
  EXPECT_NE(md.find("| estimate.R.angle_deg bin |"), std::string::npos) << md;
  EXPECT_NE(md.find("| gains.K1 bin |"), std::string::npos) << md;
  for (const char* f : {"campaign_0_cdf.svg", "campaign_0_scatter.svg", "campaign_0_rate_0.svg"})
    EXPECT_TRUE(fs::exists(out + "/figures/" + f)) << f;
  // The CDF ends at the success rate: it is over all runs, not the converged ones.
  const nlohmann::json j = nlohmann::json::parse(Slurp(Dir() + "/t1/campaign.json"));
  std::stringstream cdf(Slurp(out + "/figures/campaign_0_cdf.dat"));
  std::string line, last;
  while (std::getline(cdf, line)) last = line;
  // The .dat files keep 10 significant digits.
  EXPECT_NEAR(std::stod(last.substr(last.find(' ') + 1)), j["success_rate"].get<double>(), 1e-9);
}

// uvs tune --samples on the same execution layer: its evaluations are the same over threads
// and (built with MPI) over two ranks.
TEST_F(CampaignCli, TuneSamplesGiveTheSameEvaluationsOverThreadsAndRanks) {
  const std::string args = "tune --preset thesis-sim2 --samples 3 --perturb-rotation 10 --max-evals 4 ";
  auto evaluations = [](const std::string& dir) {  // wall_s, the last column, aside
    std::stringstream in(Slurp(dir + "/evaluations.csv"));
    std::vector<std::string> rows;
    for (std::string line; std::getline(in, line);) rows.push_back(line.substr(0, line.rfind(',')));
    return rows;
  };
  const CommandResult one = RunUvs(args + "--threads 1 -o " + Dir() + "/tune1");
  ASSERT_EQ(one.code, 0) << one.err;
  const CommandResult two = RunUvs(args + "--threads 2 -o " + Dir() + "/tune2");
  ASSERT_EQ(two.code, 0) << two.err;
  EXPECT_GE(evaluations(Dir() + "/tune1").size(), 4u);  // the header and 3 evaluations at least
  EXPECT_EQ(evaluations(Dir() + "/tune1"), evaluations(Dir() + "/tune2"));
#ifdef UVS_MPIEXEC
  const CommandResult mpi = RunUvs(args + "--threads 1 -o " + Dir() + "/tunempi",
                                   std::string(UVS_MPIEXEC) + " --allow-run-as-root --oversubscribe -np 2 ");
  ASSERT_EQ(mpi.code, 0) << mpi.err;
  EXPECT_EQ(evaluations(Dir() + "/tune1"), evaluations(Dir() + "/tunempi"));
#endif
}

#ifdef UVS_MPIEXEC
// Ranks of one node ask Open MPI for ob1 (shared memory) instead of its default selection,
// which first opens the fabric transports (pml cm, ucx): 0.2 s of every start (execute.cpp).
// A user's choice, mpirun --mca pml, stands. Read from Open MPI's own selection log
// (pml_base_verbose; its "found loaded component NAME" lines name what was opened).
TEST(CampaignMpi, RanksOfOneNodeUseSharedMemoryUnlessTheUserChoseAPml) {
  const std::string d = TempDir("uvs_campaign_pml_");
  const std::string mpirun = std::string(UVS_MPIEXEC) + " --allow-run-as-root --oversubscribe -np 2 --mca pml_base_verbose 10 ";
  const std::string args = "campaign --preset thesis-sim2 --runs 2 --threads 1 --force -o " + d;
  const CommandResult ours = RunUvs(args + "/default", mpirun);
  ASSERT_EQ(ours.code, 0) << ours.err;
  EXPECT_NE(ours.err.find("component ob1 selected"), std::string::npos) << ours.err;
  EXPECT_EQ(ours.err.find("found loaded component cm"), std::string::npos) << ours.err;
  const CommandResult users = RunUvs(args + "/chosen", mpirun + "--mca pml ob1,cm ");
  ASSERT_EQ(users.code, 0) << users.err;
  EXPECT_NE(users.err.find("found loaded component cm"), std::string::npos) << users.err;
}
#endif

}  // namespace
}  // namespace uvs
