// The uvs executable end to end: exit codes, one-line errors, nothing written on bad input.
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <regex>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/common/files.hpp"
#include "tests/common/uvs_command.hpp"
#include "tests/common/random_scenarios.hpp"

namespace {

using uvs::Slurp;

using uvs::CommandResult;

std::string TempDir() { return uvs::TempDir("uvs_cli_"); }

CommandResult Uvs(const std::string& args) { return uvs::RunUvs(args); }

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

bool Exists(const std::string& path) { return std::ifstream(path).good(); }

TEST(Cli, HelpAndVersion) {
  const CommandResult help = Uvs("--help");
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("model"), std::string::npos);
  const CommandResult mhelp = Uvs("model --help");
  EXPECT_EQ(mhelp.code, 0);
  EXPECT_NE(mhelp.out.find("--preset"), std::string::npos);
  EXPECT_EQ(Uvs("").code, 2);  // no verb
  EXPECT_EQ(Uvs("frobnicate").code, 2);
}

// Every option that takes a value shows its default in --help ("--margin FLOAT=0"), and
// --no-certificate is a plain flag (issue 14 item 13: it printed as "--no-certificate{false}").
TEST(Cli, HelpShowsEveryDefault) {
  const std::regex takes_value(R"(^\s+(-\w,)?--[\w-]+ [A-Z][A-Z0-9,.=]*)");
  for (const char* verb : {"model", "simulate", "identify", "verify", "tune", "report"}) {
    const CommandResult h = Uvs(std::string(verb) + " --help");
    ASSERT_EQ(h.code, 0) << verb;
    std::istringstream lines(h.out);
    int options = 0;
    for (std::string line; std::getline(lines, line);) {
      std::smatch m;
      if (!std::regex_search(line, m, takes_value)) continue;
      ++options;
      const std::string head = line.substr(0, line.find("  ", m.length() - 1));
      EXPECT_TRUE(head.find('=') != std::string::npos || line.find("REQUIRED") != std::string::npos)
          << verb << ": " << line;
    }
    EXPECT_GT(options, 0) << verb << ":\n" << h.out;
    EXPECT_EQ(h.out.find("{false}"), std::string::npos) << verb;
  }
  const std::string tune = Uvs("tune --help").out;
  EXPECT_NE(tune.find("--max-evals INT=200"), std::string::npos) << tune;
  EXPECT_NE(tune.find("--decades NUMBER=1.5"), std::string::npos) << tune;
  const std::string verify = Uvs("verify --help").out;
  EXPECT_NE(verify.find("--certificate-budget FLOAT:FINITE=10"), std::string::npos) << verify;
  EXPECT_NE(verify.find("--no-certificate "), std::string::npos) << verify;
  // The plain flag still skips the certificate.
  const CommandResult v = Uvs("verify --preset thesis-sim2 --set sim.duration=1 --set 'camera.image_size=[800, 1000]' "
                              "--no-certificate");
  EXPECT_NE(v.out.find("certificate: not computed (not asked for)"), std::string::npos) << v.out;
}

// README "Your first scenario" shows examples/first-scenario.toml verbatim, and it runs to
// the band as the README says (issue 14 item 14).
TEST(Cli, FirstScenarioOfTheReadmeRuns) {
  const std::string file = std::string(UVS_SOURCE_DIR) + "/examples/first-scenario.toml";
  const std::string text = Slurp(file);
  ASSERT_FALSE(text.empty());
  EXPECT_NE(Slurp(std::string(UVS_SOURCE_DIR) + "/README.md").find("```toml\n" + text + "```"), std::string::npos);
  const std::string dir = TempDir();
  const CommandResult r = Uvs("simulate " + file + " -o " + dir + "/first --verify");
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json summary = nlohmann::json::parse(Slurp(dir + "/first/summary.json"));
  EXPECT_EQ(summary["status"], "converged") << summary.dump();
  EXPECT_NE(r.err.find("estimate.R replaced by the nearest rotation"), std::string::npos) << r.err;
}

TEST(Cli, ModelPrintsThesisInitialPixels) {
  const CommandResult r = Uvs("model --preset thesis-sim1");
  ASSERT_EQ(r.code, 0) << r.err;
  // xi at q0, the thesis's Table 4.1 initial features (0.001 px in the printed digits).
  const double want[] = {410.89, 520.01, 413.25, 510.51, 420.05, 537.36};
  const auto pos = r.out.find("\"xi\": [");
  ASSERT_NE(pos, std::string::npos) << r.out;
  std::stringstream ss(r.out.substr(pos + 7));
  for (double w : want) {
    double v;
    char sep;
    ss >> v >> sep;
    EXPECT_NEAR(v, w, 0.01);
  }
  for (const char* key : {"\"H\"", "\"G\"", "\"C_dq\"", "\"tool\"", "\"depth\"", "\"xi_d\""})
    EXPECT_NE(r.out.find(key), std::string::npos) << key;
}

TEST(Cli, ModelAtGivenJointsAndToFile) {
  const std::string dir = TempDir();
  const CommandResult r = Uvs("model --preset thesis-sim2 --q 0,0,0 --dq 1,2,3 -o " + dir + "/m.json");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string json = Slurp(dir + "/m.json");
  // H(0)_11 of the reference table in shared/data/puma560.md.
  EXPECT_NE(json.find("2.891"), std::string::npos) << json;
  EXPECT_NE(json.find("3.859"), std::string::npos);  // C qdot at qdot = (1, 2, 3)
  EXPECT_EQ(Uvs("model --preset thesis-sim2 --q 0,0").code, 2);
  EXPECT_EQ(Uvs("model --preset thesis-sim2 --q a,b,c").code, 2);
}

TEST(Cli, MalformedScenarioGivesExitTwoAndOneLine) {
  const std::string dir = TempDir();
  std::string text = Slurp(std::string(UVS_SOURCE_DIR) + "/scenarios/thesis-sim1.toml");
  const std::string good = "K1 = 0.04";
  ASSERT_NE(text.find(good), std::string::npos);
  text.replace(text.find(good), good.size(), "K1 = -0.04");
  WriteFile(dir + "/bad.toml", text);
  const CommandResult r = Uvs("model " + dir + "/bad.toml -o " + dir + "/out.json");
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_FALSE(Exists(dir + "/out.json")) << "nothing is written on bad input";
  // One line naming the file, the line and the key.
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  int line = 1 + std::count(text.begin(), text.begin() + text.find("K1 = -0.04"), '\n');
  EXPECT_NE(r.err.find("bad.toml:" + std::to_string(line) + ": key 'gains.K1'"), std::string::npos)
      << r.err;
}

TEST(Cli, BadSourcesGiveExitTwo) {
  EXPECT_EQ(Uvs("model --preset nope").code, 2);
  EXPECT_EQ(Uvs("model /nonexistent.toml").code, 2);
  EXPECT_EQ(Uvs("model").code, 2);  // neither file nor preset
  EXPECT_EQ(Uvs("model x.toml --preset thesis-sim1").code, 2);
  const CommandResult r = Uvs("model --preset thesis-sim1 --set gains.Kv=-1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--set gains.Kv"), std::string::npos) << r.err;
}

TEST(Cli, PresetsAreListed) {
  const CommandResult r = Uvs("presets");
  EXPECT_EQ(r.code, 0);
  for (const char* p : {"thesis-sim1", "thesis-sim2", "thesis-experiment"})
    EXPECT_NE(r.out.find(p), std::string::npos) << p;
  // The robots too, with n and the convention (issue 14 item 8).
  EXPECT_NE(r.out.find("puma560-akb-3dof\tn = 3, convention = \"modified\""), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("puma560-std\tn = 6, convention = \"standard\""), std::string::npos) << r.out;
}

}  // namespace

namespace {

TEST(CliSimulate, WritesTheOutputFolder) {
  const std::string dir = TempDir() + "/run";
  const CommandResult r = Uvs("simulate --preset thesis-sim2 --set sim.duration=5 -o " + dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << "one line: " << r.out;
  EXPECT_NE(r.out.find("not_converged"), std::string::npos) << r.out;
  const std::string summary = Slurp(dir + "/summary.json");
  for (const char* key : {"\"status\"", "\"reason\"", "\"final_error_px\"", "\"max_error_px\"",
                          "\"convergence_time_s\"", "\"max_torque\"", "\"theta_angle_deg\"",
                          "\"solver\"", "\"steps\"", "\"rhs_evals\"", "\"jac_evals\"",
                          "\"error_test_fails\"", "\"nonlinear_conv_fails\"", "\"wall_time_s\""})
    EXPECT_NE(summary.find(key), std::string::npos) << key;
  const std::string traj = Slurp(dir + "/trajectory.csv");
  const std::string header = traj.substr(0, traj.find('\n'));
  for (const char* col : {"t,q1,q2,q3,dq1,dq2,dq3,tau1,tau2,tau3,u1,v1,u2,v2,u3,v3,eu1,ev1",
                          "z1,z2,z3,theta1", "theta12,V,Vdot_expected", "theta_angle,au_hat,av_hat,u0_hat,v0_hat,skew_hat"})
    EXPECT_NE(header.find(col), std::string::npos) << col << " in " << header;
  EXPECT_EQ(std::count(traj.begin(), traj.end(), '\n'), 1 + 501);  // header + 0..5 s every 0.01 s
  // The resolved scenario runs again to the same result.
  const std::string again = TempDir() + "/again";
  ASSERT_EQ(Uvs("simulate " + dir + "/scenario.toml -o " + again).code, 0);
  EXPECT_EQ(Slurp(again + "/trajectory.csv"), traj);
  // history = "current" keeps no samples: history.csv is its header alone (issue 14 item 11).
  EXPECT_EQ(Slurp(dir + "/history.csv"), "t,q1,q2,q3,u1,v1,u2,v2,u3,v3,removed_at\n");
}

TEST(CliSimulate, HistoryAndSampledColumns) {
  const std::string dir = TempDir() + "/rec";
  const CommandResult r = Uvs("simulate --preset thesis-sim2 --set sim.duration=1 --set adaptation.history=recorded "
                              "--set sim.mode=sampled -o " + dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string hist = Slurp(dir + "/history.csv");
  EXPECT_EQ(hist.rfind("t,q1,q2,q3,u1,v1,u2,v2,u3,v3,removed_at\n", 0), 0u) << hist;
  const std::string traj = Slurp(dir + "/trajectory.csv");
  EXPECT_NE(traj.substr(0, traj.find('\n')).find("mu1,mv1,mu2,mv2,mu3,mv3"), std::string::npos);
}

TEST(CliSimulate, IntegratorSplitOnTorqueHeldRunsOnlyAndAutoPicksIt) {
  const std::string dir = TempDir() + "/split";
  for (const char* which : {"auto", "split"}) {
    const CommandResult r = Uvs(std::string("simulate --preset thesis-experiment --set sim.duration=1 --integrator ") +
                                which + " -o " + dir + " --force");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(Slurp(dir + "/summary.json").find("\"integrator\": \"split\""), std::string::npos) << which;
  }
  // The joint loop continuous: theta-hat acts on the torque inside the interval, no split.
  const CommandResult bad = Uvs("simulate --preset thesis-experiment --set sim.joint_period=0 --set sim.velocity=exact "
                                "--integrator split -o " + TempDir() + "/nosplit");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("sim.joint_period = 0"), std::string::npos) << bad.err;
  EXPECT_FALSE(Exists(TempDir() + "/nosplit/summary.json"));
}

TEST(CliSimulate, StoppedRunExitsThreeAndStillWrites) {
  const std::string dir = TempDir() + "/stop";
  const CommandResult r = Uvs("simulate --preset thesis-experiment --set sim.joint_period=0.12 --set sim.duration=3 -o " + dir);
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("left the image"), std::string::npos) << r.err;
  EXPECT_NE(Slurp(dir + "/summary.json").find("\"stopped\""), std::string::npos);
  EXPECT_TRUE(Exists(dir + "/trajectory.csv"));
}

TEST(CliSimulate, BadInputExitsTwoAndWritesNothing) {
  const std::string dir = TempDir() + "/bad";
  const CommandResult r = Uvs("simulate --preset thesis-sim2 --set sim.mode=discrete -o " + dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("sim.mode"), std::string::npos) << r.err;
  EXPECT_FALSE(Exists(dir + "/summary.json"));
  EXPECT_EQ(Uvs("simulate --preset thesis-sim2").code, 2);  // -o is required
  // A failed rerun leaves an earlier output untouched.
  ASSERT_EQ(Uvs("simulate --preset thesis-sim2 --set sim.duration=0.1 -o " + dir).code, 0);
  const std::string before = Slurp(dir + "/summary.json");
  EXPECT_EQ(Uvs("simulate --preset thesis-sim2 --set gains.K1=0 -o " + dir).code, 2);
  EXPECT_EQ(Slurp(dir + "/summary.json"), before);
}

}  // namespace

namespace {

TEST(CliIdentify, IdentifiesTheCameraFromASimulationAndComparesOnline) {
  const std::string dir = TempDir();
  ASSERT_EQ(Uvs("simulate --preset thesis-sim2 --set sim.duration=10 -o " + dir + "/sim").code, 0);
  const CommandResult r = Uvs("identify " + dir + "/sim/trajectory.csv --preset thesis-sim2 --every 5 --compare " +
                              dir + "/sim -o " + dir + "/id");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("success"), std::string::npos) << r.out;
  const std::string json = Slurp(dir + "/id/identification.json");
  for (const char* key : {"\"singular_values\"", "\"observability\"", "\"rank\": 11", "\"iterations\"",
                          "\"termination\"", "\"initial_cost\"", "\"final_cost\"", "\"inliers\"",
                          "\"outlier_samples\"", "\"intrinsics_std\"", "\"reprojection_px\"", "\"truth\"",
                          "\"angle_rad\"", "\"online\"", "\"angle_to_offline_rad\"", "\"R\"", "\"t\""})
    EXPECT_NE(json.find(key), std::string::npos) << key;
  const std::string yaml = Slurp(dir + "/id/camera.yaml");
  for (const char* key : {"camera_matrix:", "distortion_model: plumb_bob", "rectification_matrix:",
                          "projection_matrix:", "data: [800"})
    EXPECT_NE(yaml.find(key), std::string::npos) << key << "\n" << yaml;
  EXPECT_EQ(yaml.find("image_width"), std::string::npos);  // thesis-sim2 has no image size
  const std::string res = Slurp(dir + "/id/residuals.csv");
  EXPECT_EQ(res.rfind("sample,t,point,ru,rv,norm,weight,outlier,excluded\n", 0), 0u);
}

// Issue 14 item 1: a noisy sampled run is identified from its measured pixels mu, mv (said in
// the message and in identification.json), not from the noise-free u, v beside them.
TEST(CliIdentify, SampledRunIsIdentifiedFromTheMeasuredColumns) {
  const std::string dir = TempDir();
  ASSERT_EQ(Uvs("simulate --preset thesis-sim2 --set sim.duration=4 --set sim.mode=sampled --set sim.sample_period=0.04 "
                "--set noise.pixel_sigma=0.5 -o " + dir + "/sim").code, 0);
  const CommandResult r = Uvs("identify " + dir + "/sim/trajectory.csv --preset thesis-sim2 -o " + dir + "/id");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("(pixels mu,mv)"), std::string::npos) << r.out;
  const nlohmann::json j = nlohmann::json::parse(Slurp(dir + "/id/identification.json"));
  EXPECT_EQ(j["pixel_columns"], "mu,mv");
  // 0.5 px noise per coordinate: |r| has an rms near 0.5 sqrt(2) (11 parameters fitted).
  EXPECT_GT(j["reprojection_px"]["rms"].get<double>(), 0.3);
  const CommandResult t = Uvs("identify " + dir + "/sim/trajectory.csv --preset thesis-sim2 --pixel-columns u,v -o " +
                              dir + "/id_true");
  ASSERT_EQ(t.code, 0) << t.err;
  const nlohmann::json jt = nlohmann::json::parse(Slurp(dir + "/id_true/identification.json"));
  EXPECT_EQ(jt["pixel_columns"], "u,v");
  EXPECT_LT(jt["reprojection_px"]["rms"].get<double>(), 1e-6);  // the noise-free pixels: exact
  EXPECT_EQ(Uvs("identify " + dir + "/sim/trajectory.csv --preset thesis-sim2 --pixel-columns mu -o " + dir +
                "/id_bad").code, 2);
}

TEST(CliIdentify, CoplanarLogExitsFour) {
  const std::string dir = TempDir();
  // A turntable whose points all lie at one height: coplanar whatever the motion.
  WriteFile(dir + "/table.toml", std::string(uvs::kCoplanarTurntable) + R"(
[estimate]
au = 800
av = 800
u0 = 320
v0 = 240
R = [[0.8, 0.6, 0], [0.36, -0.48, -0.8], [-0.48, 0.64, -0.6]]
[task]
q0 = [0]
dq0 = [1.0]
desired_q = [0]
[gains]
Kp = 0
Kv = 0.01
K1 = 1
K2 = 0
[sim]
duration = 2
)");
  ASSERT_EQ(Uvs("simulate " + dir + "/table.toml -o " + dir + "/sim").code, 0);
  const CommandResult r = Uvs("identify " + dir + "/sim/trajectory.csv --scenario " + dir + "/table.toml -o " + dir + "/id");
  EXPECT_EQ(r.code, 4) << r.out << r.err;
  EXPECT_NE(r.err.find("the points lie in a plane: theta is not identifiable, rank 8 of 11"), std::string::npos) << r.err;
  EXPECT_TRUE(Exists(dir + "/id/identification.json"));
  EXPECT_EQ(Uvs("identify " + dir + "/sim/trajectory.csv --scenario " + dir +
                "/table.toml --allow-rank-deficient -o " + dir + "/id2").code == 4, false);
}

TEST(CliIdentify, BadLogExitsTwoWithTheLine) {
  const std::string dir = TempDir();
  WriteFile(dir + "/bad.csv", "t,q1,q2,q3,u1,v1,u2,v2,u3,v3\n0,1,2,3,1,2,3,4,5,6\n0.1,1,2,nan,1,2,3,4,5,6\n");
  const CommandResult r = Uvs("identify " + dir + "/bad.csv --preset thesis-sim2 -o " + dir + "/id");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("bad.csv:3"), std::string::npos) << r.err;
  EXPECT_FALSE(Exists(dir + "/id/identification.json"));
  const CommandResult s = Uvs("identify " + dir + "/bad.csv --preset thesis-sim2 --skip-bad-rows -o " + dir + "/id");
  EXPECT_NE(s.err.find("skipped line 3"), std::string::npos) << s.err;
  EXPECT_EQ(s.code, 4);  // one sample of 3 points: fewer than 6 distinct points
  // --delimiter: the same log with semicolons, the same error (issue 14 item 10).
  WriteFile(dir + "/semi.csv", "t;q1;q2;q3;u1;v1;u2;v2;u3;v3\n0;1;2;3;1;2;3;4;5;6\n0.1;1;2;nan;1;2;3;4;5;6\n");
  const CommandResult d = Uvs("identify " + dir + "/semi.csv --delimiter ';' --preset thesis-sim2 -o " + dir + "/id");
  EXPECT_EQ(d.code, 2);
  EXPECT_NE(d.err.find("semi.csv:3: key 'q3': expected a finite number, found \"nan\""), std::string::npos) << d.err;
}

}  // namespace

namespace {

TEST(CliVerify, PassesOnThePresetAndWritesItsFiles) {
  const std::string dir = TempDir() + "/ver";
  const CommandResult r = Uvs("verify --preset thesis-sim2 --set sim.duration=10 -o " + dir);
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  for (const char* name : {"lyapunov_identity", "lyapunov_rise", "rank_Y", "psi_rank", "L_hat_rank",
                           "H_positive_definite", "Hdot_minus_2C_skew", "diagnosis:", "certificate:"})
    EXPECT_NE(r.out.find(name), std::string::npos) << name << "\n" << r.out;
  const std::string json = Slurp(dir + "/verify.json");
  for (const char* key : {"\"checks\"", "\"name\"", "\"verdict\"", "\"value\"", "\"tolerance\"", "\"t_worst\"",
                          "\"note\"", "\"diagnosis\"", "\"state\"", "\"certificate\"", "\"c_star\"", "\"lambda\"",
                          "\"V0\"", "\"certified\"", "\"boundary_q\"", "\"K1_max\"", "\"angle_max_deg\""})
    EXPECT_NE(json.find(key), std::string::npos) << key;
  const std::string ts = Slurp(dir + "/timeseries.csv");
  EXPECT_EQ(ts.rfind("t,V,Vdot_expected,identity_deviation,error_px,theta_angle,rank_Y", 0), 0u) << ts.substr(0, 200);
}

TEST(CliVerify, FailingCheckExitsOneAndTrajectoryIsReadBack) {
  const std::string dir = TempDir();
  EXPECT_EQ(Uvs("verify --preset thesis-sim2 --set 'estimate={theta = [1, 2, 3, 0, 2, 4, 6, 0, 3, 6, 9, 1]}' "
                "--set gains.K1=1e6 --set sim.duration=0.5").code, 1);
  ASSERT_EQ(Uvs("simulate --preset thesis-sim2 --set sim.duration=5 --verify -o " + dir + "/sim").code, 0);
  EXPECT_NE(Slurp(dir + "/sim/summary.json").find("\"verify\""), std::string::npos);
  const CommandResult r = Uvs("verify --trajectory " + dir + "/sim");
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_EQ(Uvs("verify --trajectory " + dir + "/nothing").code, 2);
  // Bad certificate options are bad input (2), before anything runs.
  EXPECT_EQ(Uvs("verify --preset thesis-sim2 --certificate-budget 0").code, 2);
  EXPECT_EQ(Uvs("verify --preset thesis-sim2 --certificate-gap 1.5").code, 2);
  EXPECT_EQ(Uvs("verify --trajectory " + dir + "/sim --preset thesis-sim2").code, 2);
}

}  // namespace

namespace {

const char* kFastTask = "--preset thesis-sim2 --set 'task.desired_q=[1.52, 0.0, 0.25]' --set sim.duration=10 "
                        "--set sim.converged_px=2 --seed 3 --max-evals 40 --torque-limit 3,34,3 --horizon 6";

std::string BestOf(const std::string& json) {
  const auto b = json.find("\"best\"");
  return b == std::string::npos ? "" : json.substr(b, json.find("\"constraint_margins\"") - b);
}

TEST(CliTune, WritesItsFilesAndResumesAKilledRun) {
  const std::string dir = TempDir();
  const CommandResult a = Uvs(std::string("tune ") + kFastTask + " -o " + dir + "/a");
  ASSERT_EQ(a.code, 0) << a.err;
  EXPECT_NE(a.out.find("success"), std::string::npos);
  const std::string ja = Slurp(dir + "/a/tune.json");
  for (const char* key : {"\"start\"", "\"best\"", "\"gains\"", "\"convergence_time_s\"", "\"constraint_margins\"",
                          "\"algorithm\"", "\"evaluations\"", "\"wall_time_s\"", "\"seed\""})
    EXPECT_NE(ja.find(key), std::string::npos) << key;
  const std::string ev = Slurp(dir + "/a/evaluations.csv");
  EXPECT_EQ(ev.rfind("index,stage,x1,x2,x3,x4,objective,plain_objective,violation,feasible,time_1,wall_s\n", 0), 0u);
  // tuned.toml keeps the user's form (issue 14 item 6): the preset named, scalar gains as numbers.
  const std::string tuned_text = Slurp(dir + "/a/tuned.toml");
  EXPECT_NE(tuned_text.find("preset = \"puma560-akb-3dof\""), std::string::npos) << tuned_text;
  EXPECT_EQ(tuned_text.find("[[robot.links]]"), std::string::npos) << tuned_text;
  EXPECT_TRUE(std::regex_search(tuned_text, std::regex("\nKp = [0-9.e+-]+\n"))) << tuned_text;
  // tuned.toml runs as a scenario over the horizon and reproduces the reported convergence time.
  ASSERT_EQ(Uvs("simulate " + dir + "/a/tuned.toml -o " + dir + "/check").code, 0);
  const nlohmann::json tuned = nlohmann::json::parse(Slurp(dir + "/a/tune.json"));
  const nlohmann::json check = nlohmann::json::parse(Slurp(dir + "/check/summary.json"));
  EXPECT_EQ(check["t_final"].get<double>(), 6.0);
  EXPECT_EQ(check["convergence_time_s"].get<double>(), tuned["best"]["convergence_time_s"][0].get<double>());
  // Killed part-way, then resumed: the same end.
  std::system(("timeout -s KILL 0.25 " + std::string(UVS_EXE) + " tune " + kFastTask + " -o " + dir +
               "/b >/dev/null 2>&1").c_str());
  const CommandResult b = Uvs(std::string("tune ") + kFastTask + " --resume " + dir + "/b");
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_EQ(BestOf(Slurp(dir + "/b/tune.json")), BestOf(ja));
  EXPECT_FALSE(BestOf(ja).empty());
  // --resume DIR alone: the scenarios and options come from DIR/tune_options.json (issue 14 item 5).
  // (killed later than b: tune_options.json is written first, then the evaluations; a run that
  // finished is resumed by replaying every evaluation, with the same end)
  std::system(("timeout -s KILL 0.6 " + std::string(UVS_EXE) + " tune " + kFastTask + " -o " + dir +
               "/c >/dev/null 2>&1").c_str());
  const CommandResult c = Uvs("tune --resume " + dir + "/c");
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_EQ(BestOf(Slurp(dir + "/c/tune.json")), BestOf(ja));
  EXPECT_EQ(Uvs("tune --resume " + dir + "/c --seed 4").code, 2);  // another option than the run's
  EXPECT_EQ(Uvs("tune --resume " + dir + "/nothing-here").code, 2);
}

TEST(CliTune, InformationGammaTunesEpsilonAndTunedTomlCarriesIt) {
  // calibrating has information Gamma: epsilon is the fifth column of evaluations.csv, tune.json
  // gives it at the start and the best point, tuned.toml holds the best; --fix epsilon=V pins it.
  const std::string dir = TempDir();
  const std::string task = "--preset calibrating --set sim.duration=3 --set adaptation.gamma_epsilon=1e-3 "
                           "--objective calibration --seed 2 --max-evals 6 ";
  const CommandResult a = Uvs("tune " + task + "-o " + dir + "/a");
  ASSERT_TRUE(a.code == 0 || a.code == 5) << a.err;
  EXPECT_EQ(Slurp(dir + "/a/evaluations.csv").rfind("index,stage,x1,x2,x3,x4,x5,objective", 0), 0u);
  const nlohmann::json j = nlohmann::json::parse(Slurp(dir + "/a/tune.json"));
  EXPECT_EQ(j["variables"].back().get<std::string>(), "log10 epsilon");
  EXPECT_EQ(j["start"]["gamma_epsilon"].get<double>(), 1e-3);
  const double best = j["best"]["gamma_epsilon"].get<double>();
  const std::string tuned = Slurp(dir + "/a/tuned.toml");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(tuned, m, std::regex("\ngamma_epsilon = ([0-9.e+-]+)\n"))) << tuned;
  EXPECT_EQ(std::stod(m[1]), best);
  const CommandResult b = Uvs("tune " + task + "--fix epsilon=2e-4 -o " + dir + "/b");
  ASSERT_TRUE(b.code == 0 || b.code == 5) << b.err;
  EXPECT_EQ(Slurp(dir + "/b/evaluations.csv").rfind("index,stage,x1,x2,x3,x4,objective", 0), 0u);
  EXPECT_EQ(nlohmann::json::parse(Slurp(dir + "/b/tune.json"))["best"]["gamma_epsilon"].get<double>(), 2e-4);
  EXPECT_EQ(Uvs("tune " + task + "--fix epsilon=0 -o " + dir + "/c").code, 2);
}

TEST(CliTune, InfeasibleExitsFive) {
  const std::string dir = TempDir();
  const CommandResult r = Uvs("tune --preset thesis-sim2 --set sim.duration=5 --max-evals 10 --torque-limit 0.1 -o " + dir);
  EXPECT_EQ(r.code, 5) << r.out << r.err;
  EXPECT_NE(r.err.find("no evaluated gains met every limit"), std::string::npos) << r.err;
  EXPECT_EQ(Uvs("tune --preset thesis-sim2 --torque-limit 1,2 -o " + dir).code, 2);  // 2 limits for 3 joints
  EXPECT_EQ(Uvs("tune --preset thesis-sim2 --fix K9=1 -o " + dir).code, 2);
}

}  // namespace

namespace {

TEST(CliReport, WritesThePageAndRejectsBadFolders) {
  const std::string dir = TempDir();
  ASSERT_EQ(Uvs("simulate --preset thesis-sim2 --set sim.duration=2 -o " + dir + "/sim").code, 0);
  const CommandResult r = Uvs("report " + dir + "/sim -o " + dir + "/rep");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("index.html"), std::string::npos);
  EXPECT_TRUE(Exists(dir + "/rep/index.html"));
  EXPECT_TRUE(Exists(dir + "/rep/summary.md"));
  EXPECT_EQ(Uvs("report " + dir + "/missing -o " + dir + "/rep2").code, 2);
  EXPECT_FALSE(Exists(dir + "/rep2/index.html"));
}

}  // namespace

namespace {

// Issue 11 item 4: one bad sample of a 161-row log (thesis-sim2 every 0.5 s, noise free).
// `row` 47 is sample 45 (t = 22.5 s, u1 = 459.5); `column` is replaced by `value`.
std::string WithField(const std::string& csv, int row, const std::string& column, const std::string& value) {
  std::istringstream in(csv);
  std::string line, out, header;
  for (int k = 1; std::getline(in, line); ++k) {
    if (k == 1) header = line;
    if (k == row) {
      std::vector<std::string> f;
      std::stringstream hs(header), ls(line);
      int col = 0, want = -1;
      for (std::string h; std::getline(hs, h, ','); ++col) want = h == column ? col : want;
      for (std::string v; std::getline(ls, v, ',');) f.push_back(v);
      f.at(want) = value;
      line.clear();
      for (std::size_t c = 0; c < f.size(); ++c) line += (c ? "," : "") + f[c];
    }
    out += line + "\n";
  }
  return out;
}

TEST(CliIdentify, OneBadSampleNeitherFlipsTheRankNorWrecksTheCamera) {
  const std::string dir = TempDir();
  ASSERT_EQ(Uvs("simulate --preset thesis-sim2 --set sim.output_period=0.5 -o " + dir + "/sim").code, 0);
  const std::string log = Slurp(dir + "/sim/trajectory.csv");
  WriteFile(dir + "/u600.csv", WithField(log, 47, "u1", "600"));
  WriteFile(dir + "/q0.csv", WithField(log, 47, "q2", "0"));
  for (const char* name : {"u600", "q0"}) {
    const CommandResult r = Uvs("identify " + dir + "/" + name + ".csv --preset thesis-sim2 -o " + dir + "/" + name);
    ASSERT_EQ(r.code, 0) << name << ": " << r.out << r.err;
    const nlohmann::json j = nlohmann::json::parse(Slurp(dir + "/" + name + "/identification.json"));
    EXPECT_EQ(j["linear"]["rank"], 11) << name;
    EXPECT_EQ(j["start"]["excluded_samples"], std::vector<int>{45}) << name;
    // Noise-free log, the bad observations out of the nonlinear stage: the camera is exact.
    EXPECT_NEAR(j["camera"]["intrinsics"]["au"].get<double>(), 800.0, 1e-6 * 800) << name;
    EXPECT_NE(r.err.find("sample 45 (t = 22.5 s)"), std::string::npos) << r.err;
  }
  const nlohmann::json q0 = nlohmann::json::parse(Slurp(dir + "/q0/identification.json"));
  EXPECT_EQ(q0["nonlinear"]["pose_outlier_samples"], std::vector<int>{45});
  const std::string res = Slurp(dir + "/q0/residuals.csv");
  EXPECT_EQ(res.rfind("sample,t,point,ru,rv,norm,weight,outlier,excluded\n", 0), 0u);
  const std::size_t at = res.find("\n45,");  // sample 45's first point
  ASSERT_NE(at, std::string::npos);
  const std::string row = res.substr(at + 1, res.find('\n', at + 1) - at - 1);
  EXPECT_EQ(row.rfind("45,22.5,1,", 0), 0u) << row;  // sample, its stamp, point
  EXPECT_EQ(row.substr(row.size() - 4), ",2,1") << row;  // outlier sample, left out
}

}  // namespace
