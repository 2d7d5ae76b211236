// respira rest-shape SCENE.json --posture supine|upright --out DIR: the
// unloaded rest shape of a scene whose meshes are an observed, loaded
// geometry (registration/rest_shape_scene.h, sim/rest_shape.h). Writes
// DIR/scene.json with its meshes (the rest shape, with the posture's gravity
// and, supine, the table) and DIR/rest_shape.json (iterations, residual in mm).
// DIR is replaced as a whole (data_io::RunDirectory).
//
// Exit codes: 0 converged; 2 bad input; 3 the fixed point did not reach the
// tolerance (the best iterate is written all the same).
#include <memory>

#include "commands/commands.h"
#include "commands/phantom/phantom.h"
#include "exit_codes.h"
#include "log.h"
#include "respira/data_io/error.h"
#include "respira/data_io/run_directory.h"
#include "respira/phantoms/phantom.h"
#include "respira/registration/rest_shape_scene.h"
#include "version.h"

namespace respira::apps {

namespace {

struct RestShapeArgs {
  std::string scene, out, posture;
  double tolerance_mm = 0.01;
  int max_iterations = 30;
  int threads = 1;
  double max_settle_s = 30.0;
  bool force = false;
};

int RunRestShape(const RestShapeArgs& a) {
  const phantoms::Posture posture = phantom::PostureOption(a.posture);
  if (posture == phantoms::Posture::kNone)
    throw data_io::IoError("--posture", "", "a rest shape needs a load: expected supine or upright, got 'none'");
  if (!(a.tolerance_mm > 0)) throw data_io::IoError("--tolerance-mm", "", "must be positive");
  if (a.max_iterations < 1) throw data_io::IoError("--max-iterations", "", "must be at least 1");
  if (!(a.max_settle_s > 0)) throw data_io::IoError("--max-settle-s", "", "must be positive");
  registration::RestShapeSceneOptions o;
  o.gravity_m_per_s2 = phantoms::GravityOf(posture);
  o.table = posture == phantoms::Posture::kSupine;
  o.rest.tolerance_m = a.tolerance_mm * 1e-3;
  o.rest.max_iterations = a.max_iterations;
  o.rest.equilibrium.max_time_s = a.max_settle_s;
  o.threads = a.threads;
  const std::string command = "respira rest-shape '" + a.scene + "' --posture " + a.posture + " --out '" + a.out + "'";
  data_io::RunDirectory run_dir(a.out, {a.force, command, std::string(kVersion) + " (git " + kGitCommit + ")"});
  Info("rest shape of %s, posture %s%s\n", a.scene.c_str(), a.posture.c_str(), o.table ? " (on a table)" : "");
  const registration::RestShapeSceneReport r =
      registration::WriteRestShapeScene(a.scene, o, run_dir.staging(), run_dir.staging() + "/.work");
  run_dir.Commit();
  for (const std::string& p : r.problems) Warning("%s", p.c_str());
  Summary("%s\n", r.summary.message.c_str());
  Console().SummaryField("iterations", r.summary.iterations);
  Console().SummaryField("residual_mm", r.summary.final_residual_m() * 1e3);
  Summary("outputs in %s: scene.json (the rest shape), its meshes, rest_shape.json\n", a.out.c_str());
  return r.summary.converged ? kExitSuccess : kExitSimulationFailed;
}

}  // namespace

void AddRestShapeCommand(CLI::App& app, CommandRunner& run) {
  auto args = std::make_shared<RestShapeArgs>();
  auto* cmd = app.add_subcommand(
      "rest-shape", "The unloaded rest shape of a scene whose meshes are an observed, loaded geometry");
  cmd->footer(
      "The rest shape X is the backward-displacement fixed point X <- X + (x_obs - x_eq(X)), x_eq the static\n"
      "equilibrium under the posture's gravity (supine: -y, on a table plane behind the back; upright: -z).\n"
      "Writes DIR/scene.json + meshes (the rest shape with those loads) and DIR/rest_shape.json.\n"
      "Exit codes: 0 converged; 2 bad input; 3 not converged (the best iterate is written).");
  cmd->add_option("scene", args->scene, "Scene file (JSON) of the observed geometry")->required();
  cmd->add_option("--posture", args->posture, "supine (gravity -y, on a table) or upright (gravity -z)")->required();
  cmd->add_option("--out", args->out, "Output directory")->required();
  cmd->add_option("--tolerance-mm", args->tolerance_mm, "Stop when max |x_eq - x_obs| is below this (mm)")
      ->capture_default_str();
  cmd->add_option("--max-iterations", args->max_iterations, "Fixed-point iterations at most")->capture_default_str();
  cmd->add_option("--max-settle-s", args->max_settle_s, "Simulated time allowed per equilibrium (s)")
      ->capture_default_str();
  cmd->add_option("--threads", args->threads, "Threads of the settling runs")->capture_default_str();
  cmd->add_flag("--force", args->force,
                "Write into an output directory holding files respira did not write (they are kept)");
  cmd->callback([args, &run] { run = [args] { return RunRestShape(*args); }; });
}

}  // namespace respira::apps
