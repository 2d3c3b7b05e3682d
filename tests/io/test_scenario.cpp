// Scenario loading: the presets reproduce the thesis's pixels, every validation rule of
// shared/spec/files.md rejects its bad input with file, line, key, expected and found.
#include <fstream>

#include <gtest/gtest.h>

#include "core/features.hpp"
#include "io/scenario_io.hpp"

namespace uvs {
namespace {

// The presets were reconstructed to reproduce the listed pixels to 0.001 px; the issue asks
// for 0.01 px.
constexpr double kPixelTol = 0.01;

Eigen::VectorXd Pixels(std::initializer_list<double> v) {
  Eigen::VectorXd x(v.size());
  int i = 0;
  for (double d : v) x(i++) = d;
  return x;
}

void ExpectPixels(const Eigen::VectorXd& got, const Eigen::VectorXd& want) {
  ASSERT_EQ(got.size(), want.size());
  for (int i = 0; i < got.size(); ++i) EXPECT_NEAR(got(i), want(i), kPixelTol) << "coordinate " << i;
}

const Eigen::VectorXd kXi0 = Pixels({410.89, 520.01, 413.25, 510.51, 420.05, 537.36});

TEST(Presets, ThesisSimulationOneReproducesListedPixels) {
  const Scenario s = LoadScenarioPreset("thesis-sim1");
  const Vector12d th = s.camera.Theta();
  ExpectPixels(ProjectFeatures(s.robot, s.features, th, s.task.q0).xi, kXi0);
  ExpectPixels(ProjectFeatures(s.robot, s.features, th, s.task.desired_q).xi,
               Pixels({300.42, 346.14, 306.19, 360.28, 295.00, 329.10}));
  EXPECT_DOUBLE_EQ(s.gains.K2, 0.00012);
  EXPECT_EQ(s.sim.mode, SimMode::kContinuous);
}

TEST(Presets, ThesisSimulationTwoReproducesListedPixels) {
  const Scenario s = LoadScenarioPreset("thesis-sim2");
  const Vector12d th = s.camera.Theta();
  ExpectPixels(ProjectFeatures(s.robot, s.features, th, s.task.q0).xi, kXi0);
  ExpectPixels(ProjectFeatures(s.robot, s.features, th, s.task.desired_q).xi,
               Pixels({459.46, 582.06, 452.69, 577.73, 476.67, 590.52}));
  EXPECT_DOUBLE_EQ(s.sim.duration, 80.0);
}

TEST(Presets, ThesisExperimentLoadsAsSampled) {
  const Scenario s = LoadScenarioPreset("thesis-experiment");
  EXPECT_EQ(s.sim.mode, SimMode::kSampled);
  EXPECT_EQ(s.sim.velocity, VelocitySource::kDifference);
  EXPECT_TRUE(s.noise.quantize);
  ASSERT_TRUE(s.camera.has_image_size);
  EXPECT_EQ(s.camera.width, 768);
  EXPECT_EQ(s.camera.height, 576);
  EXPECT_NEAR(s.gains.Kv(0, 0), 0.5 * 180.0 / M_PI, 1e-9);  // 0.5 N m s/deg
  // The wrist is about 3 m in front of the camera.
  const Image im = ProjectFeatures(s.robot, s.features, s.camera.Theta(), s.task.q0);
  EXPECT_GT(im.z.minCoeff(), 2.5);
  EXPECT_LT(im.z.maxCoeff(), 3.5);
}

TEST(Presets, UnknownPresetNamesTheKnownOnes) {
  try {
    LoadScenarioPreset("thesis-sim9");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("thesis-sim1"), std::string::npos) << e.what();
  }
}

TEST(Presets, ResolvedTomlReadsBackToTheSameScenario) {
  for (const PresetInfo& p : ScenarioPresets()) {
    const Scenario a = LoadScenarioPreset(p.name);
    const std::string text = ScenarioToToml(a);
    const Scenario b = ParseScenario(text, "resolved");
    // Equal but for the comment naming the robot preset (b's robot came from links).
    std::string expected = text;
    const auto c = expected.find("# expanded from preset");
    ASSERT_NE(c, std::string::npos);
    expected.erase(c, expected.find('\n', c) + 1 - c);
    EXPECT_EQ(ScenarioToToml(b), expected) << p.name;
    EXPECT_EQ(a.camera.Theta(), b.camera.Theta());
    EXPECT_EQ(a.estimate.Theta(), b.estimate.Theta());
    EXPECT_EQ(a.task.desired_q, b.task.desired_q);
    const DynamicsTerms da = EvaluateDynamics(a.robot, a.task.q0, a.task.q0);
    const DynamicsTerms db = EvaluateDynamics(b.robot, b.task.q0, b.task.q0);
    EXPECT_EQ(da.H, db.H);
    EXPECT_EQ(da.Cdq, db.Cdq);
  }
}

// tuned.toml is written in the user's form (issue 14 item 6): the preset named, not expanded;
// the shortest numbers that read back exactly; Kp and Kv in the shape given; desired pixels as
// pixels. It parses back to the same scenario, and writes again to the same text.
TEST(Presets, WrittenAsGivenKeepsTheUsersForm) {
  std::string user;
  for (const PresetInfo& p : ScenarioPresets())
    if (p.name == "thesis-sim1") user = p.text;
  const auto dq = user.find("desired_q = ");
  ASSERT_NE(dq, std::string::npos);
  user.erase(dq, user.find('\n', dq) + 1 - dq);  // the target as pixels instead
  const Scenario a = ParseScenario(user, "user.toml",
                                   {"gains.K1=0.03", "gains.Kv=[2.0, 2.5, 3.0]",
                                    "task.desired_pixels=[[300.42, 346.14], [306.19, 360.28], [295.0, 329.1]]"});
  TomlForm form;
  form.as_given = true;
  const std::string text = ScenarioToToml(a, form);
  EXPECT_NE(text.find("preset = \"puma560-akb-3dof\""), std::string::npos) << text;
  EXPECT_EQ(text.find("[[robot.links]]"), std::string::npos) << text;
  EXPECT_NE(text.find("K1 = 0.03\n"), std::string::npos) << text;
  EXPECT_NE(text.find("Kp = 2e-05\n"), std::string::npos) << text;  // a number stays a number
  EXPECT_NE(text.find("Kv = [2.0, 2.5, 3.0]\n"), std::string::npos) << text;
  EXPECT_NE(text.find("desired_pixels = [[300.42, 346.14]"), std::string::npos) << text;
  EXPECT_EQ(text.find("99999"), std::string::npos) << text;
  const Scenario b = ParseScenario(text, "tuned.toml");
  EXPECT_EQ(ScenarioToToml(b, form), text);
  EXPECT_EQ(ScenarioToToml(b), ScenarioToToml(a));  // the same scenario, resolved
  EXPECT_EQ(a.gains.Kv, b.gains.Kv);
  EXPECT_EQ(a.task.desired_q, b.task.desired_q);
  // A value the given shape cannot hold widens it: a scalar Kv tuned per joint is a vector.
  Scenario c = LoadScenarioPreset("thesis-sim1");
  c.gains.Kv.diagonal() << 1.0, 2.0, 3.0;
  EXPECT_NE(ScenarioToToml(c, form).find("Kv = [1.0, 2.0, 3.0]\n"), std::string::npos);
  c.gains.Kv(0, 1) = c.gains.Kv(1, 0) = 0.5;
  EXPECT_NE(ScenarioToToml(c, form).find("Kv = [[1.0, 0.5, 0.0], "), std::string::npos);
}

// ---- A minimal valid scenario, and one bad variant per validation rule.

const char* kBase = R"(name = "base"
[robot]
preset = "puma560-akb-3dof"
[camera]
au = 800.0
av = 900
u0 = 300.0
v0 = 400.0
R = [[0, 1, 0], [-0.0896376994959, 0, 0.995974438843], [0.995974438843, 0, 0.0896376994959]]
t = [-0.178262889375, -0.0940598373482, 2.51041074159]
[estimate]
au = 900.0
av = 920.0
u0 = 350.0
v0 = 490.0
R = [[0, 1, 0], [0.310217228116, 0, 0.950665699066], [0.950665699066, 0, -0.310217228116]]
t = [0, 0, 2]
[features]
points = [[-0.00564592578428, -0.022197215907, 0.00871900690971], [-0.00105490557798, 0.0226616736821, -0.0274101338378], [0.00825704617489, -0.00557132188535, 0.0585024509812]]
[task]
q0 = [1.46939226736, 0.038778731883, 0.199822694571]
desired_q = [1.2305198274, -1.0775524671, -1.87104965945]
[gains]
Kp = 2e-05
Kv = 2.0
K1 = 0.04
K2 = 0.00012
[sim]
mode = "continuous"
)";

int LineOf(const std::string& text, const std::string& needle) {
  const auto pos = text.find(needle);
  if (pos == std::string::npos) return -1;
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + pos, '\n'));
}

struct BadCase {
  const char* name;
  const char* find;     // text in kBase to replace ("" = append)
  const char* replace;
  const char* key;      // the key the error must name
  const char* message;  // a piece of the expected/found text
  const char* line_of;  // the error's line is the line holding this text in the bad file
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

class BadScenario : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadScenario, IsRejectedWithFileLineKeyExpectedAndFound) {
  const BadCase& c = GetParam();
  std::string text = kBase;
  if (std::string(c.find).empty()) {
    text += c.replace;
  } else {
    const auto pos = text.find(c.find);
    ASSERT_NE(pos, std::string::npos) << c.find;
    text.replace(pos, std::string(c.find).size(), c.replace);
  }
  try {
    ParseScenario(text, "bad.toml");
    FAIL() << "accepted: " << c.name;
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(e.file(), "bad.toml") << msg;
    EXPECT_EQ(e.key(), c.key) << msg;
    EXPECT_NE(msg.find(c.message), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "one line: " << msg;
    EXPECT_FALSE(e.expected().empty());
    EXPECT_EQ(e.line(), LineOf(text, c.line_of)) << msg;
    EXPECT_EQ(msg.rfind("bad.toml:" + std::to_string(e.line()) + ": key '" + c.key + "'", 0), 0u)
        << msg;
  }
}

const BadCase kBadCases[] = {
    {"unknown_key", "K2 = 0.00012", "K2 = 0.00012\nK3 = 1.0", "gains.K3", "unknown key 'K3'", "K3 ="},
    {"unknown_top_key", "[sim]", "[simulation]", "simulation", "unknown key", "[simulation]"},
    {"wrong_type", "Kv = 2.0", "Kv = \"fast\"", "gains.Kv", "found \"fast\"", "Kv ="},
    {"string_for_number", "au = 800.0", "au = \"800\"", "camera.au", "a number > 0", "au = \"800\""},
    {"missing_required", "K1 = 0.04\n", "", "gains.K1", "no value (required)", "[gains]"},
    {"missing_table", "[gains]\nKp = 2e-05\nKv = 2.0\nK1 = 0.04\nK2 = 0.00012\n", "", "gains",
     "a table [gains]", "name ="},
    {"non_finite", "u0 = 300.0", "u0 = nan", "camera.u0", "a finite number", "u0 = nan"},
    {"infinite_in_array", "t = [0, 0, 2]", "t = [0, 0, inf]", "estimate.t", "3 numbers", "t = [0, 0, inf]"},
    {"kp_not_spd", "Kp = 2e-05", "Kp = [[1e-5, 0], [0, -1e-5]]", "gains.Kp", "positive-definite", "Kp ="},
    {"kp_not_symmetric", "Kp = 2e-05", "Kp = [[1e-5, 1e-6], [0, 1e-5]]", "gains.Kp", "non-symmetric", "Kp ="},
    {"kp_negative", "Kp = 2e-05", "Kp = -2e-05", "gains.Kp", "positive", "Kp ="},
    {"kv_zero", "Kv = 2.0", "Kv = 0.0", "gains.Kv", "3 numbers > 0 (the diagonal)", "Kv ="},
    {"kv_matrix_not_spd", "Kv = 2.0", "Kv = [[1, 2, 0], [2, 1, 0], [0, 0, 1]]", "gains.Kv",
     "symmetric positive-definite", "Kv ="},
    {"kv_wrong_length", "Kv = 2.0", "Kv = [1.0, 2.0]", "gains.Kv", "3 numbers", "Kv ="},
    {"k1_not_positive", "K1 = 0.04", "K1 = 0", "gains.K1", "a number > 0", "K1 ="},
    {"k2_negative", "K2 = 0.00012", "K2 = -1e-4", "gains.K2", "a number >= 0", "K2 ="},
    {"rotation_not_orthonormal",
     "R = [[0, 1, 0], [-0.0896376994959, 0, 0.995974438843]",
     "R = [[0, 1, 0], [0.09, 0, 1]", "camera.R", "orthonormal", "R = [[0, 1, 0], [0.09"},
    {"rotation_mirror", "R = [[0, 1, 0], [0.310217228116, 0, 0.950665699066], [0.950665699066, 0, -0.310217228116]]",
     "R = [[0, 1, 0], [0.310217228116, 0, 0.950665699066], [-0.950665699066, 0, 0.310217228116]]",
     "estimate.R", "det = -1", "R = [[0, 1, 0], [0.310217228116, 0, 0.950665699066], [-0.95"},
    {"rotation_wrong_shape", "R = [[0, 1, 0], [0.310217228116, 0, 0.950665699066], [0.950665699066, 0, -0.310217228116]]",
     "R = [[0, 1, 0], [0.310217228116, 0, 0.950665699066]]", "estimate.R", "3x3", "R = [[0, 1, 0], [0.310217228116, 0, 0.950665699066]]"},
    {"point_behind_camera_q0", "t = [-0.178262889375, -0.0940598373482, 2.51041074159]",
     "t = [-0.178262889375, -0.0940598373482, -2.51041074159]", "camera.t", "base origin in the camera frame",
     "t = [-0.178262889375, -0.0940598373482, -2.51"},
    // The cases of issue 14 item 9: each refused before the run, with the fix in the message.
    {"kv_matrix_names_every_form", "Kv = 2.0", "Kv = [[1, 2, 0], [2, 1, 0], [0, 0, 1]]", "gains.Kv",
     "a number > 0, 3 numbers > 0 (the diagonal) or a 3 x 3 symmetric positive-definite matrix", "Kv ="},
    {"rotation_reflection", "R = [[0, 1, 0], [0.310217228116, 0, 0.950665699066], [0.950665699066, 0, -0.310217228116]]",
     "R = [[0, 1, 0], [0.310217228116, 0, 0.950665699066], [-0.950665699066, 0, 0.310217228116]]\northonormalize = true",
     "estimate.R", "a reflection", "R = [[0, 1, 0], [0.310217228116, 0, 0.950665699066], [-0.95"},
    {"orthonormalize_too_far", "R = [[0, 1, 0], [0.310217228116, 0, 0.950665699066], [0.950665699066, 0, -0.310217228116]]",
     "R = [[0.5, 1, 0], [0.31, 0, 0.95], [0.95, 0.5, -0.31]]\northonormalize = true", "estimate.R",
     "not a rounded rotation", "R = [[0.5"},
    {"rotation_tolerance_named", "R = [[0, 1, 0], [-0.0896376994959, 0, 0.995974438843], [0.995974438843, 0, 0.0896376994959]]",
     "R = [[0, 1, 0], [-0.0896, 0, 0.996], [0.996, 0, 0.0896]]", "camera.R", "<= 1e-09 (up to 1e-05 is rounded",
     "R = [[0, 1, 0], [-0.0896,"},
    {"feature_far_from_tool", "points = [[-0.00564592578428, -0.022197215907, 0.00871900690971]",
     "points = [[3.5, 0, 0]", "features.points", "within 2 m of the tool", "points ="},
    // u0 310 px lower: the start (u 100-110 px) inside, the target (u -15 to -4 px) left of the image.
    {"desired_outside_image", "u0 = 300.0", "u0 = -10.0\nimage_size = [640, 600]", "task.desired_q",
     "inside camera.image_size [640, 600]", "desired_q ="},
    {"q0_wrong_length", "q0 = [1.46939226736, 0.038778731883, 0.199822694571]", "q0 = [1.4, 0.03]",
     "task.q0", "3 numbers", "q0 ="},
    {"dq0_wrong_length", "[task]\n", "[task]\ndq0 = [0, 0, 0, 0]\n", "task.dq0", "3 numbers", "dq0 ="},
    {"both_desired", "desired_q = [", "desired_pixels = [[1, 2], [3, 4], [5, 6]]\ndesired_q = [",
     "task.desired_pixels", "exactly one", "desired_pixels ="},
    {"no_desired", "desired_q = [1.2305198274, -1.0775524671, -1.87104965945]\n", "", "task.desired_q",
     "exactly one", "[task]"},
    {"desired_pixels_wrong_count", "desired_q = [1.2305198274, -1.0775524671, -1.87104965945]",
     "desired_pixels = [[300, 346], [306, 360]]", "task.desired_pixels", "3x2", "desired_pixels ="},
    {"too_few_points", "points = [[-0.00564592578428, -0.022197215907, 0.00871900690971], ",
     "points = [", "features.points", "3 to 16 points", "points ="},
    {"point_wrong_width", "points = [[-0.00564592578428, -0.022197215907, 0.00871900690971]",
     "points = [[-0.00564592578428, -0.022197215907]", "features.points", "3-number", "points ="},
    {"unknown_robot", "preset = \"puma560-akb-3dof\"", "preset = \"puma900\"", "robot.preset",
     "puma560-akb-3dof", "preset ="},
    {"bad_enum", "mode = \"continuous\"", "mode = \"discrete\"", "sim.mode", "\"sampled\"", "mode ="},
    {"noise_in_continuous", "", "[noise]\npixel_sigma = 0.5\n", "noise.pixel_sigma",
     "no noise or quantization", "pixel_sigma ="},
    {"quantize_in_continuous", "", "[noise]\nquantize = true\n", "noise.quantize",
     "no noise or quantization", "quantize ="},
    {"difference_needs_joint_period", "mode = \"continuous\"", "mode = \"sampled\"\nvelocity = \"difference\"",
     "sim.velocity", "joint_period > 0", "velocity ="},
    {"joint_period_not_divisor", "mode = \"continuous\"",
     "mode = \"sampled\"\nsample_period = 0.005\njoint_period = 0.002", "sim.joint_period",
     "whole number", "joint_period ="},
    {"negative_duration", "mode = \"continuous\"", "duration = -1.0", "sim.duration", "> 0", "duration ="},
    {"negative_delay", "mode = \"continuous\"", "delay_samples = -2", "sim.delay_samples", "an integer in [0, ",
     "delay_samples ="},
    {"delay_not_integer", "mode = \"continuous\"", "delay_samples = 1.5", "sim.delay_samples",
     "an integer", "delay_samples ="},
    {"bool_type", "mode = \"continuous\"", "stop_on_convergence = 1", "sim.stop_on_convergence",
     "true or false", "stop_on_convergence ="},
    {"bad_history", "", "[adaptation]\nhistory = \"all\"\n", "adaptation.history", "\"recorded\"", "history ="},
    {"offline_without_samples", "", "[adaptation]\nhistory = \"offline\"\n", "adaptation.samples",
     "[[adaptation.samples]]", "[adaptation]"},
    {"offline_sample_wrong_q", "",
     "[adaptation]\nhistory = \"offline\"\n[[adaptation.samples]]\nq = [1, 2]\npixels = [[1, 2], [3, 4], [5, 6]]\n",
     "adaptation.samples[1].q", "3 numbers", "q = [1, 2]"},
    {"samples_without_offline", "",
     "[adaptation]\nhistory = \"recorded\"\n[[adaptation.samples]]\nq = [1, 2, 3]\npixels = [[1, 2], [3, 4], [5, 6]]\n",
     "adaptation.samples", "only with history", "[[adaptation.samples]]"},
    {"theta_and_intrinsics", "[estimate]\n", "[estimate]\ntheta = [1,0,0,0, 0,1,0,0, 0,0,1,2]\n",
     "estimate.au", "not both", "au = 900.0"},
    {"theta_wrong_length", "[estimate]\nau = 900.0\nav = 920.0\nu0 = 350.0\nv0 = 490.0\nR = [[0, 1, 0], [0.310217228116, 0, 0.950665699066], [0.950665699066, 0, -0.310217228116]]\nt = [0, 0, 2]\n",
     "[estimate]\ntheta = [1, 2, 3]\n", "estimate.theta", "12 numbers", "theta ="},
    {"image_size_not_whole", "[camera]\n", "[camera]\nimage_size = [640.5, 480]\n", "camera.image_size",
     "two whole numbers", "image_size ="},
    {"link_negative_mass", "preset = \"puma560-akb-3dof\"",
     "[[robot.links]]\nalpha = 0\na = 0\nd = 0\nm = -1", "robot.links[1].m", ">= 0", "m = -1"},
    {"preset_and_links", "preset = \"puma560-akb-3dof\"",
     "preset = \"puma560-akb-3dof\"\n[[robot.links]]\nalpha = 0\na = 0\nd = 0\nm = 1", "robot.links",
     "not both", "[[robot.links]]"},
};

INSTANTIATE_TEST_SUITE_P(Rules, BadScenario, ::testing::ValuesIn(kBadCases),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(Scenario, BaseIsValidAndDefaultsAreTheSpecsValues) {
  const Scenario s = ParseScenario(kBase, "base.toml");
  EXPECT_EQ(s.name, "base");
  EXPECT_DOUBLE_EQ(s.camera.K.av, 900.0);  // an integer where a float is expected
  EXPECT_EQ(s.adaptation.history, HistoryMode::kCurrent);
  EXPECT_DOUBLE_EQ(s.adaptation.record_period, 0.1);
  EXPECT_EQ(s.adaptation.record_max, 20);
  EXPECT_DOUBLE_EQ(s.sim.duration, 20.0);
  EXPECT_DOUBLE_EQ(s.sim.output_period, 0.01);
  EXPECT_DOUBLE_EQ(s.sim.sample_period, 0.002);
  EXPECT_DOUBLE_EQ(s.sim.rtol, 1e-8);
  EXPECT_DOUBLE_EQ(s.sim.atol, 1e-10);
  EXPECT_DOUBLE_EQ(s.sim.converged_px, 1.0);
  EXPECT_EQ(s.noise.seed, 1u);
  EXPECT_TRUE(s.warnings.empty());
}

TEST(Scenario, SyntaxErrorNamesTheLine) {
  std::string text = kBase;
  text.replace(text.find("K1 = 0.04"), 9, "K1 = = 0.04");
  try {
    ParseScenario(text, "syntax.toml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), LineOf(text, "K1 = = 0.04")) << e.what();
    EXPECT_NE(std::string(e.what()).find("valid TOML"), std::string::npos);
  }
}

TEST(Scenario, OrthonormalizeAcceptsThesisRotationWithWarning) {
  std::string text = kBase;
  const std::string bad = "R = [[0, 1, 0], [0.31, 0, 0.95], [0.95, 0, -0.31]]";
  const auto pos = text.find("R = [[0, 1, 0], [0.310217228116");
  text.replace(pos, text.find('\n', pos) - pos, bad + "\northonormalize = true");
  const Scenario s = ParseScenario(text, "ortho.toml");
  std::string why;
  EXPECT_TRUE(IsRotation(s.estimate.R, 1e-12, &why)) << why;
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("estimate.R replaced by the nearest rotation"), std::string::npos);
  // Without orthonormalize the same matrix is refused.
  text.replace(text.find("orthonormalize = true"), 21, "");
  EXPECT_THROW(ParseScenario(text, "ortho.toml"), InputError);
}

// A rotation typed to 6 digits is accepted (the nearest rotation, with a warning); the
// thesis's printed true R, 0.127 from a rotation, is accepted with orthonormalize (issue 14 item 9).
TEST(Scenario, RotationTypedToSixDigitsAndThePrintedThesisRotationAreAccepted) {
  std::string text = kBase;
  const std::string exact = "R = [[0, 1, 0], [-0.0896376994959, 0, 0.995974438843], [0.995974438843, 0, 0.0896376994959]]";
  text.replace(text.find(exact), exact.size(), "R = [[0, 1, 0], [-0.0896377, 0, 0.995974], [0.995974, 0, 0.0896377]]");
  Scenario s = ParseScenario(text, "typed.toml");
  std::string why;
  EXPECT_TRUE(IsRotation(s.camera.R, 1e-12, &why)) << why;
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("typed to about 6 digits"), std::string::npos) << s.warnings[0];
  text = kBase;
  text.replace(text.find(exact), exact.size(), "R = [[0, 1, 0], [0.09, 0, 1], [1, 0, 0.09]]\northonormalize = true");
  s = ParseScenario(text, "printed.toml");
  EXPECT_TRUE(IsRotation(s.camera.R, 1e-12, &why)) << why;
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("|R - nearest|_F = 0.127"), std::string::npos) << s.warnings[0];
}

TEST(Scenario, ZeroKpAndMissingEstimateTranslationAreWarnings) {
  std::string text = kBase;
  text.replace(text.find("Kp = 2e-05"), 10, "Kp = 0");
  text.replace(text.find("t = [0, 0, 2]\n"), 14, "");
  const Scenario s = ParseScenario(text, "w.toml");
  EXPECT_EQ(s.gains.Kp, Eigen::Matrix2d::Zero());
  EXPECT_EQ(s.estimate.t, Vector3d(0, 0, 1));
  ASSERT_EQ(s.warnings.size(), 2u);
}

TEST(Scenario, GainShapes) {
  std::string text = kBase;
  text.replace(text.find("Kv = 2.0"), 8, "Kv = [1, 2, 3]");
  text.replace(text.find("Kp = 2e-05"), 10, "Kp = [[2e-5, 1e-6], [1e-6, 3e-5]]");
  const Scenario s = ParseScenario(text, "g.toml");
  EXPECT_EQ(s.gains.Kv, Eigen::Vector3d(1, 2, 3).asDiagonal().toDenseMatrix());
  EXPECT_DOUBLE_EQ(s.gains.Kp(0, 1), 1e-6);
}

TEST(Scenario, DesiredPixelsAreTurnedIntoJointAngles) {
  std::string text = kBase;
  const std::string dq = "desired_q = [1.2305198274, -1.0775524671, -1.87104965945]";
  text.replace(text.find(dq), dq.size(),
               "desired_pixels = [[300.42, 346.14], [306.19, 360.28], [295.00, 329.10]]");
  // Start the fit near the pose so it finds the same branch as the preset.
  text.replace(text.find("q0 = [1.46939226736, 0.038778731883, 0.199822694571]"), 52,
               "q0 = [1.2, -1.0, -1.8]");
  const Scenario s = ParseScenario(text, "px.toml");
  EXPECT_LT(s.task.desired_residual_px, 0.01);
  ExpectPixels(ProjectFeatures(s.robot, s.features, s.camera.Theta(), s.task.desired_q).xi,
               Pixels({300.42, 346.14, 306.19, 360.28, 295.00, 329.10}));
  EXPECT_TRUE(s.warnings.empty());
  // A target no rigid motion reaches is reported with its residual.
  text.replace(text.find("[295.00, 329.10]"), 16, "[395.00, 329.10]");
  const Scenario far = ParseScenario(text, "px.toml");
  ASSERT_EQ(far.warnings.size(), 1u);
  EXPECT_NE(far.warnings[0].find("unreachable by"), std::string::npos) << far.warnings[0];
}

TEST(Scenario, LinksTableMatchesThePreset) {
  const Scenario preset = LoadScenarioPreset("thesis-sim1");
  std::string text = kBase;
  text.replace(text.find("preset = \"puma560-akb-3dof\""), 27,
               "tool = { R = [[1, 0, 0], [0, 0, -1], [0, 1, 0]], t = [-0.0203, -0.4331, 0] }\n"
               "[[robot.links]]\nalpha = 0\na = 0\nd = 0\nm = 0\ninertia = [0, 0, 0.35]\n"
               "[[robot.links]]\nalpha = -1.5707963267948966\na = 0\nd = 0.2435\nm = 17.4\n"
               "com = [0.068, 0.006, -0.016]\ninertia = [0.130, 0.524, 0.539]\n"
               "[[robot.links]]\nalpha = 0\na = 0.4318\nd = -0.0934\nm = 4.8\n"
               "com = [0, -0.070, 0.014]\ninertia = [[0.066, 0, 0], [0, 0.0125, 0], [0, 0, 0.066]]\n");
  const Scenario s = ParseScenario(text, "links.toml");
  const VectorNd q = preset.task.q0;
  const DynamicsTerms a = EvaluateDynamics(s.robot, q, q), b = EvaluateDynamics(preset.robot, q, q);
  EXPECT_LT((a.H - b.H).norm(), 1e-14);
  EXPECT_LT((a.Cdq - b.Cdq).norm(), 1e-13);
  ExpectPixels(ProjectFeatures(s.robot, s.features, s.camera.Theta(), q).xi, kXi0);
}

TEST(Scenario, SetOverridesValuesAndBlamesTheFlag) {
  const Scenario s = LoadScenarioPreset("thesis-sim2", {"gains.Kp=4e-5", "sim.mode=sampled",
                                                        "sim.duration=20", "noise.seed=7"});
  EXPECT_DOUBLE_EQ(s.gains.Kp(0, 0), 4e-5);
  EXPECT_EQ(s.sim.mode, SimMode::kSampled);
  EXPECT_DOUBLE_EQ(s.sim.duration, 20.0);
  EXPECT_EQ(s.noise.seed, 7u);
  try {
    LoadScenarioPreset("thesis-sim2", {"gains.K1=-1"});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "--set gains.K1");
    EXPECT_EQ(e.key(), "gains.K1");
  }
  EXPECT_THROW(LoadScenarioPreset("thesis-sim2", {"gains.K9=1"}), InputError);
  EXPECT_THROW(LoadScenarioPreset("thesis-sim2", {"noequals"}), InputError);
}

TEST(Scenario, IdentifyNeedsOnlyRobotAndFeatures) {
  const std::string text = R"(name = "log"
[robot]
preset = "puma560-std"
[features]
points = [[0, 0, 0.1], [0.05, 0, 0.1], [0, 0.05, 0.1], [0, 0, 0.15]]
)";
  const Scenario s = ParseScenario(text, "id.toml", {}, ScenarioNeeds::kRobotFeatures);
  EXPECT_EQ(s.robot.n(), 6);
  EXPECT_FALSE(s.has_camera);
  EXPECT_THROW(ParseScenario(text, "id.toml"), InputError);  // a full command needs [camera]
  // Whatever else is there is still checked.
  EXPECT_THROW(ParseScenario(text + "[gains]\nKp = -1\n", "id.toml", {}, ScenarioNeeds::kRobotFeatures),
               InputError);
}

// An array in a message is written by uvs, not by toml++'s formatter (undefined behaviour on
// floats below 1 in magnitude: make asan fails this test without the fix).
TEST(Scenario, ArraysInMessagesAreWrittenWhole) {
  const std::string text = R"(name = "log"
[robot]
preset = "puma560-akb-3dof"
[features]
points = [[0, 0, 0.1], [0.05, 0, 0.1], [0, 0.05, 0.1]]
[task]
q0 = [0.5, -0.25, [0.125, []], "x"]
)";
  try {
    ParseScenario(text, "arr.toml", {}, ScenarioNeeds::kRobotFeatures);
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "task.q0");
    EXPECT_NE(e.found().find("[ 0.5, -0.25, [ 0.125, [] ], \"x\" ]"), std::string::npos) << e.found();
  }
}

TEST(Scenario, UnreadableFile) {
  try {
    LoadScenarioFile("/nonexistent/dir/x.toml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "/nonexistent/dir/x.toml");
  }
}

}  // namespace
}  // namespace uvs
