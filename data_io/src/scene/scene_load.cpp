// JSON scene -> sim::Model. See respira/data_io/scene.h and docs/SCENE_FORMAT.md.
//
// The parser walks the document once, in a fixed order (simulation,
// environment, regions, compartments, loads, constraints, joints, links,
// contacts, monitors, output), and feeds a sim::ModelBuilder. Every check that the builder would make late
// (in Build) and that can be attributed to one JSON item is made here first,
// so that the message points at that item; the remaining sim::ModelError
// messages name a region / load / compartment and are mapped back to its
// JSON pointer.
#include "respira/data_io/scene.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <set>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/mesh_checks.h"
#include "respira/data_io/mesh_io.h"
#include "respira/sim/builder.h"
#include "respira/data_io/json_node.h"

namespace respira::data_io {

namespace {

using strict_json::Json;
using strict_json::Node;
namespace fs = std::filesystem;

// Names become CSV column prefixes ("sphere.volume_m3") and JSON keys: keep
// them to characters that need no quoting anywhere.
std::string ParseName(const Node& n) {
  const std::string s = n.String();
  if (s.empty() || s.size() > 64) n.Fail("a name must have 1 to 64 characters");
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'))
      n.Fail("invalid name \"" + s + "\": use letters, digits, '_' and '-' only");
  return s;
}

sim::PiecewiseLinear ParseEvents(const Node& n) {
  const size_t count = n.ArraySize();
  if (count == 0) n.Fail("expected at least one [time_s, factor] event");
  std::vector<sim::TimeEvent> events;
  for (size_t i = 0; i < count; ++i) {
    const Node e = n.At(i);
    if (!e.is_array() || e.json().size() != 2)
      e.Fail("expected an event [time_s, factor]");
    events.push_back({e.At(0).Number(), e.At(1).Number()});
    if (i > 0 && events[i].time_s < events[i - 1].time_s)
      e.At(0).Fail("event times must not decrease (" + Node::Format(events[i].time_s) + " s after " +
                   Node::Format(events[i - 1].time_s) + " s)");
  }
  return sim::PiecewiseLinear(std::move(events));
}

struct RegionEntry {
  std::string name;
  std::string pointer;
  Mesh mesh_m;  // in metres
  std::string mesh_label;  // file name or "inline mesh", for messages
  bool closed = false;      // closed, manifold, consistently oriented
  sim::RegionKind kind = sim::RegionKind::kElastic;
};

class SceneParser {
 public:
  SceneParser(std::string file, fs::path base_dir) : file_(std::move(file)), base_dir_(std::move(base_dir)) {}

  Scene Parse(const Json& root_json) {
    const Node root(root_json, "", &file_);
    root.Keys({"format", "version", "description", "simulation", "environment", "regions", "compartments",
               "loads", "constraints", "joints", "links", "contacts", "lung_mechanics", "monitors", "output"});
    strict_json::CheckFormatHeader(root, "respira-scene", kSceneFormatVersion);

    Scene scene;
    scene.source = file_;
    ParseSimulation(root.Required("simulation"), &scene);
    if (auto env = root.Optional("environment")) ParseEnvironment(*env);
    ParseRegions(root.Required("regions"));
    if (auto c = root.Optional("compartments")) ParseCompartments(*c);
    if (auto l = root.Optional("loads")) ParseLoads(*l);
    if (auto c = root.Optional("constraints")) ParseConstraints(*c);
    if (auto j = root.Optional("joints")) ParseJoints(*j);
    if (auto l = root.Optional("links")) ParseLinks(*l);
    if (auto c = root.Optional("contacts")) ParseContacts(*c);
    if (auto l = root.Optional("lung_mechanics")) ParseLungMechanics(*l);
    if (auto m = root.Optional("monitors")) ParseMonitors(*m, &scene.options);
    if (auto o = root.Optional("output")) {
      o->Keys({"directory", "frame_point_precision"});
      if (auto d = o->Optional("directory")) {
        const std::string dir = d->String();
        if (dir.empty()) d->Fail("expected a non-empty directory");
        scene.output_directory = Resolve(dir).string();
      }
      if (auto p = o->Optional("frame_point_precision")) {
        const std::string v = p->String();
        if (v != "float64" && v != "float32") p->Fail("expected \"float64\" or \"float32\", got \"" + v + "\"");
        scene.frame_points_float32 = v == "float32";
      }
    }
    try {
      scene.model = builder_.Build();
    } catch (const sim::ModelError& e) {
      throw IoError(file_, PointerForModelError(e.what()), e.what());
    }
    return scene;
  }

 private:
  fs::path Resolve(const std::string& p) const {
    const fs::path path(p);
    if (path.is_absolute() || base_dir_.empty()) return path;
    return base_dir_ / path;
  }

  void ParseSimulation(const Node& n, Scene* scene) {
    n.Keys({"time_step_s", "duration_s", "integrator", "threads", "monitor_every_n_steps",
            "frame_every_n_steps", "max_constraint_sweeps", "stability_guard", "implicit_contraction",
            "implicit_contraction_lumping"});
    sim::SimulationOptions& o = scene->options;
    o.time_step_s = n.Required("time_step_s").Positive();
    o.duration_s = n.Required("duration_s").NonNegative();
    if (o.duration_s / o.time_step_s > 1e12)
      n.Child("duration_s").Fail("duration_s / time_step_s is absurdly large (more than 1e12 steps)");
    if (auto i = n.Optional("integrator")) {
      if (!sim::IntegratorTypeFromString(i->String(), &o.integrator))
        i->Fail("unknown integrator \"" + i->String() + "\" (expected symplectic_euler or velocity_verlet)");
    }
    if (auto t = n.Optional("threads")) o.threads = static_cast<int>(t->Integer(1, 1024));
    if (auto m = n.Optional("monitor_every_n_steps")) o.monitor_every_n_steps = static_cast<int>(m->Integer(0, 1 << 30));
    scene->frame_every_n_steps = 100;
    if (auto f = n.Optional("frame_every_n_steps")) scene->frame_every_n_steps = static_cast<int>(f->Integer(0, 1 << 30));
    if (auto c = n.Optional("implicit_contraction")) o.implicit_contraction = c->Bool();
    if (auto g = n.Optional("implicit_contraction_lumping")) {
      o.implicit_contraction_lumping = g->NonNegative();
      if (o.implicit_contraction_lumping > 1)
        g->Fail("expected a number in [0, 1], got " + Node::Format(o.implicit_contraction_lumping));
    }
    if (auto s = n.Optional("max_constraint_sweeps"))
      o.constraints.max_sweeps = static_cast<int>(s->Integer(1, 1 << 20));
    if (auto g = n.Optional("stability_guard")) {
      g->Keys({"enabled", "max_fraction_of_edge"});
      if (auto e = g->Optional("enabled")) o.guard.enabled = e->Bool();
      if (auto f = g->Optional("max_fraction_of_edge")) o.guard.max_fraction_of_edge = f->Positive();
    }
    std::string error;
    if (!o.IsValid(&error)) n.Fail(error);
  }

  void ParseEnvironment(const Node& n) {
    n.Keys({"gravity_m_per_s2"});
    if (auto g = n.Optional("gravity_m_per_s2")) builder_.SetGravity(g->Vector3());
  }

  // ---- regions

  Mesh ParseMesh(const Node& n, std::string* label) {
    if (n.Has("file"))
      n.Keys({"file", "units"});
    else
      n.Keys({"vertices", "triangles", "units"});
    const Node units = n.Required("units");
    const auto unit = LengthUnitFromString(units.String());
    if (!unit) units.Fail("unknown length unit \"" + units.String() + "\" (expected \"m\" or \"mm\")");
    Mesh mesh;
    if (n.Has("file")) {
      const Node f = n.Child("file");
      const std::string name = f.String();
      if (name.empty()) f.Fail("expected a file name");
      const fs::path path = Resolve(name);
      *label = name;
      try {
        mesh = ReadMesh(path.string(), *unit);
      } catch (const IoError& e) {
        f.Fail(e.what());
      }
    } else {
      if (!n.Has("vertices")) n.Fail("missing required key \"file\" (or \"vertices\" and \"triangles\")");
      *label = "inline mesh";
      const Node vs = n.Required("vertices");
      const Node ts = n.Required("triangles");
      const size_t nv = vs.ArraySize(), nt = ts.ArraySize();
      mesh.unit = *unit;
      mesh.V.resize(static_cast<Eigen::Index>(nv), 3);
      for (size_t i = 0; i < nv; ++i) mesh.V.row(static_cast<Eigen::Index>(i)) = vs.At(i).Vector3().transpose();
      mesh.F.resize(static_cast<Eigen::Index>(nt), 3);
      for (size_t f = 0; f < nt; ++f) {
        const Node t = ts.At(f);
        if (!t.is_array() || t.json().size() != 3) t.Fail("expected a triangle [i, j, k]");
        for (int k = 0; k < 3; ++k) {
          const Node idx = t.At(static_cast<size_t>(k));
          if (nv == 0) idx.Fail("vertex index refers to an empty vertex list");
          mesh.F(static_cast<Eigen::Index>(f), k) =
              static_cast<int>(idx.Integer(0, static_cast<long long>(nv) - 1));
        }
      }
    }
    if (mesh.F.rows() == 0) n.Fail("the mesh has no triangles");
    return mesh.InMetres();
  }

  // "membrane": {"youngs_modulus_times_thickness_N_per_m": Et, "poisson_ratio": nu,
  //              "bending_modulus_N_m": D} (sim/membrane.h); nu and D default to 0.
  static sim::MembraneParameters ParseMembrane(const Node& n) {
    n.Keys({"youngs_modulus_times_thickness_N_per_m", "poisson_ratio", "bending_modulus_N_m"});
    sim::MembraneParameters p;
    p.youngs_modulus_times_thickness_N_per_m = n.Required("youngs_modulus_times_thickness_N_per_m").NonNegative();
    if (auto nu = n.Optional("poisson_ratio")) {
      p.poisson_ratio = nu->Number();
      if (!(p.poisson_ratio > -1.0 && p.poisson_ratio <= 0.5))
        nu->Fail("expected a Poisson ratio in (-1, 0.5], got " + std::to_string(p.poisson_ratio));
    }
    if (auto d = n.Optional("bending_modulus_N_m")) p.bending_modulus_N_m = d->NonNegative();
    return p;
  }

  void ParseRegions(const Node& n) {
    const size_t count = n.ArraySize();
    if (count == 0) n.Fail("expected at least one region");
    for (size_t i = 0; i < count; ++i) {
      const Node r = n.At(i);
      r.Keys({"name", "kind", "mesh", "mass_kg", "k_elasticity_N_per_m", "stiffening_strain", "membrane",
              "damping_N_s_per_m", "closed", "share_tolerance_m", "rigid", "contraction", "layer"});
      RegionEntry entry;
      entry.pointer = r.pointer();
      entry.name = ParseName(r.Required("name"));
      for (const RegionEntry& other : regions_)
        if (other.name == entry.name) r.Child("name").Fail("a region named \"" + entry.name + "\" already exists");
      sim::RegionParameters p;
      if (auto k = r.Optional("kind")) {
        if (!sim::RegionKindFromString(k->String(), &p.kind))
          k->Fail("unknown region kind \"" + k->String() + "\" (expected rigid, elastic, muscular or layer)");
      }
      entry.kind = p.kind;
      const char* kind_name = sim::RegionKindToString(p.kind);
      // Kind-specific objects belong to their kind only.
      const std::pair<const char*, sim::RegionKind> specific[] = {
          {"rigid", sim::RegionKind::kRigid}, {"contraction", sim::RegionKind::kMuscular},
          {"layer", sim::RegionKind::kLayer}};
      for (const auto& [key, kind] : specific)
        if (p.kind != kind && r.Has(key))
          r.Child(key).Fail(std::string("\"") + key + "\" applies to " + sim::RegionKindToString(kind) +
                            " regions, not " + kind_name);
      // A layer is passive (placed from what it follows): its mass only
      // matters for reporting, hence optional.
      double layer_mass_kg = 1e-3;
      if (p.kind == sim::RegionKind::kLayer) {
        if (auto m = r.Optional("mass_kg")) layer_mass_kg = m->Positive();
      } else {
        p.mass_kg = r.Required("mass_kg").Positive();
      }
      const bool deformable = p.kind == sim::RegionKind::kElastic || p.kind == sim::RegionKind::kMuscular;
      if (auto mb = r.Optional("membrane")) {
        if (!deformable)
          mb->Fail(std::string("\"membrane\" applies to elastic and muscular regions, not ") + kind_name);
        p.membrane = ParseMembrane(*mb);
      }
      // With a membrane the shape memory is optional (0: the membrane alone).
      if (deformable && !p.membrane)
        p.k_elasticity_N_per_m = r.Required("k_elasticity_N_per_m").NonNegative();
      else if (auto k = r.Optional("k_elasticity_N_per_m")) {
        if (!deformable)
          k->Fail(std::string("k_elasticity_N_per_m applies to elastic and muscular regions, not ") + kind_name);
        p.k_elasticity_N_per_m = k->NonNegative();
      }
      if (auto e = r.Optional("stiffening_strain")) {
        if (!deformable)
          e->Fail(std::string("stiffening_strain applies to elastic and muscular regions, not ") + kind_name);
        p.stiffening_strain = e->Positive();
      }
      if (p.kind == sim::RegionKind::kLayer) {
        for (const char* key : {"damping_N_s_per_m", "share_tolerance_m"})
          if (r.Has(key))
            r.Child(key).Fail(std::string(key) + " does not apply to a layer (it has no dynamics and shares no element)");
      }
      if (auto d = r.Optional("damping_N_s_per_m")) p.damping_N_s_per_m = d->NonNegative();
      if (auto c = r.Optional("closed")) p.require_closed = c->Bool();
      if (auto s = r.Optional("share_tolerance_m")) p.share_tolerance_m = s->NonNegative();
      if (p.kind == sim::RegionKind::kRigid) {
        if (auto rg = r.Optional("rigid")) ParseRigid(*rg, &p);
      }
      const Node mesh_node = r.Required("mesh");
      entry.mesh_m = ParseMesh(mesh_node, &entry.mesh_label);
      const MeshReport report = CheckMesh(entry.mesh_m);
      entry.closed = report.closed && report.manifold && report.oriented;
      if (p.require_closed) RequireClosed(entry, "the region has \"closed\": true");
      if (p.kind == sim::RegionKind::kRigid && p.rigid_motion == sim::RigidMotion::kFree)
        RequireClosed(entry, "a free rigid region needs a closed surface for its inertia");
      try {
        if (p.kind == sim::RegionKind::kLayer) {
          const Node l = r.Required("layer");
          l.Keys({"follows", "offset_m"});
          const Node fs_node = l.Required("follows");
          const size_t nf = fs_node.ArraySize();
          if (nf == 0) fs_node.Fail("expected at least one region name");
          std::vector<std::string> follows;
          for (size_t k = 0; k < nf; ++k) {
            const std::string f = fs_node.At(k).String();
            if (std::count(follows.begin(), follows.end(), f)) fs_node.At(k).Fail("region \"" + f + "\" is listed twice");
            if (f == entry.name) fs_node.At(k).Fail("a layer cannot follow itself");
            follows.push_back(f);
            // Checked once every region is known (a layer may follow later regions).
            pending_follows_.push_back({f, fs_node.At(k).pointer()});
          }
          std::optional<double> offset;
          if (auto o = l.Optional("offset_m")) offset = o->Number();
          builder_.AddLayerRegion(entry.name, entry.mesh_m.V, entry.mesh_m.F, follows, offset, layer_mass_kg);
        } else {
          builder_.AddRegion(entry.name, entry.mesh_m.V, entry.mesh_m.F, p);
        }
      } catch (const sim::ModelError& e) {
        r.Fail(e.what());
      }
      if (p.kind == sim::RegionKind::kMuscular) {
        if (auto c = r.Optional("contraction")) ParseContraction(*c, entry);
      }
      regions_.push_back(std::move(entry));
    }
    for (const auto& [name, pointer] : pending_follows_) {
      const RegionEntry* followed = FindRegionEntry(name);
      if (followed == nullptr)
        throw IoError(file_, pointer, "a layer follows no region named \"" + name + "\"");
      if (followed->kind == sim::RegionKind::kLayer)
        throw IoError(file_, pointer, "a layer cannot follow another layer (\"" + name + "\")");
    }
  }

  const RegionEntry* FindRegionEntry(const std::string& name) const {
    for (const RegionEntry& r : regions_)
      if (r.name == name) return &r;
    return nullptr;
  }

  // regions[].rigid: {"motion": "free"|"fixed"|"driven", "drive": {...}}.
  void ParseRigid(const Node& n, sim::RegionParameters* p) const {
    n.Keys({"motion", "drive"});
    if (auto m = n.Optional("motion")) {
      if (!sim::RigidMotionFromString(m->String(), &p->rigid_motion))
        m->Fail("unknown rigid motion \"" + m->String() + "\" (expected free, fixed or driven)");
    }
    auto d = n.Optional("drive");
    if (p->rigid_motion != sim::RigidMotion::kDriven) {
      if (d) d->Fail("a drive needs \"motion\": \"driven\"");
      return;
    }
    if (!d) n.Fail("a driven rigid region needs a \"drive\"");
    d->Keys({"axis", "pivot_m", "angle_events_rad", "translation_m", "translation_events"});
    if (!d->Has("angle_events_rad") && !d->Has("translation_events"))
      d->Fail("a drive needs \"angle_events_rad\" and/or \"translation_events\"");
    if (d->Has("angle_events_rad") != d->Has("axis"))
      d->Fail("\"angle_events_rad\" and \"axis\" go together (a rotation needs both)");
    if (d->Has("translation_events") != d->Has("translation_m"))
      d->Fail("\"translation_events\" and \"translation_m\" go together");
    if (auto a = d->Optional("axis")) {
      p->drive_axis = a->Vector3();
      if (!(p->drive_axis.norm() > 0)) a->Fail("the drive axis is zero");
      p->drive_axis.normalize();
    }
    if (auto pv = d->Optional("pivot_m")) p->drive_pivot_m = pv->Vector3();
    if (auto e = d->Optional("angle_events_rad")) p->drive_angle_rad = ParseEvents(*e);
    if (auto t = d->Optional("translation_m")) p->drive_translation_m = t->Vector3();
    if (auto e = d->Optional("translation_events")) p->drive_translation_factor = ParseEvents(*e);
  }

  // regions[].contraction of a muscular region.
  void ParseContraction(const Node& n, const RegionEntry& entry) {
    n.Keys({"k_N_per_m", "rims", "direction", "min_abs_cos", "max_contraction", "activation"});
    const double k = n.Required("k_N_per_m").NonNegative();
    if (n.Has("rims") == n.Has("direction"))
      n.Fail("give exactly one of \"rims\" (attachment vertex lists) and \"direction\"");
    std::vector<int> rim_a, rim_b;
    Eigen::Vector3d direction = Eigen::Vector3d::Zero();
    const long long nv = static_cast<long long>(entry.mesh_m.V.rows());
    if (auto rims = n.Optional("rims")) {
      rims->Keys({"a", "b"});
      for (const char* side : {"a", "b"}) {
        const Node list = rims->Required(side);
        const size_t count = list.ArraySize();
        if (count == 0) list.Fail("expected at least one vertex index");
        std::vector<int>& rim = side[0] == 'a' ? rim_a : rim_b;
        for (size_t i = 0; i < count; ++i) rim.push_back(static_cast<int>(list.At(i).Integer(0, nv - 1)));
      }
      for (int v : rim_a)
        if (std::count(rim_b.begin(), rim_b.end(), v))
          rims->Fail("vertex " + std::to_string(v) + " is on both rims");
    } else {
      const Node dn = n.Child("direction");
      direction = dn.Vector3();
      if (!(direction.norm() > 0)) dn.Fail("the contraction direction is zero");
    }
    sim::FibreOptions fibres;
    if (auto c = n.Optional("min_abs_cos")) {
      fibres.min_abs_cos = c->Number();
      if (!(fibres.min_abs_cos >= 0 && fibres.min_abs_cos <= 1))
        c->Fail("expected a number in [0, 1], got " + Node::Format(fibres.min_abs_cos));
    }
    if (auto c = n.Optional("max_contraction")) {
      fibres.max_contraction = c->Number();
      if (!(fibres.max_contraction >= 0 && fibres.max_contraction < 1))
        c->Fail("expected a number in [0, 1), got " + Node::Format(fibres.max_contraction));
    }
    const Node an = n.Required("activation");
    const sim::Activation activation = ParseActivation(an);
    try {
      builder_.AddMuscleContraction(entry.name, rim_a, rim_b, direction, k, activation, fibres);
    } catch (const sim::ModelError& e) {
      n.Fail(e.what());
    }
  }

  // {"events": [[t_s, a], ...]} or {"periodic": {...}}; a in [0, 1].
  sim::Activation ParseActivation(const Node& n) const {
    n.Keys({"events", "periodic"});
    if (n.Has("events") == n.Has("periodic")) n.Fail("give exactly one of \"events\" and \"periodic\"");
    sim::Activation a;
    if (auto e = n.Optional("events")) {
      a = sim::Activation::Events(ParseEvents(*e));
      for (size_t i = 0; i < e->json().size(); ++i) {
        const Node v = e->At(i).At(1);
        const double x = v.Number();
        if (!(x >= 0 && x <= 1)) v.Fail("an activation must lie in [0, 1], got " + Node::Format(x));
      }
    } else {
      const Node p = n.Child("periodic");
      p.Keys({"period_s", "contraction_s", "relaxation_s", "start_s", "peak"});
      sim::PeriodicActivation pa;
      pa.period_s = p.Required("period_s").Positive();
      pa.contraction_s = p.Required("contraction_s").Positive();
      pa.relaxation_s = p.Required("relaxation_s").Positive();
      if (auto s = p.Optional("start_s")) pa.start_s = s->Number();
      if (auto pk = p.Optional("peak")) {
        pa.peak = pk->Number();
        if (!(pa.peak >= 0 && pa.peak <= 1)) pk->Fail("expected a number in [0, 1], got " + Node::Format(pa.peak));
      }
      if (pa.contraction_s + pa.relaxation_s > pa.period_s)
        p.Fail("contraction_s + relaxation_s (" + Node::Format(pa.contraction_s + pa.relaxation_s) +
               " s) exceeds period_s (" + Node::Format(pa.period_s) + " s)");
      a = sim::Activation::Periodic(pa);
    }
    std::string error;
    if (!a.IsValid(&error)) n.Fail(error);
    return a;
  }

  void RequireClosed(const RegionEntry& entry, const std::string& why) const {
    try {
      RequireClosedManifold(entry.mesh_m, entry.mesh_label);
    } catch (const IoError& e) {
      throw IoError(file_, entry.pointer + "/mesh", std::string(e.what()) + " (required because " + why + ")");
    }
  }

  int RegionIndex(const Node& n) const {
    const std::string name = n.String();
    for (size_t r = 0; r < regions_.size(); ++r)
      if (regions_[r].name == name) return static_cast<int>(r);
    n.Fail("no region named \"" + name + "\"");
  }

  // ---- compartments

  void ParseCompartments(const Node& n) {
    const size_t count = n.ArraySize();
    for (size_t i = 0; i < count; ++i) {
      const Node c = n.At(i);
      c.Keys({"name", "regions", "tolerance_relative", "contents_density_kg_per_m3"});
      const std::string name = ParseName(c.Required("name"));
      if (compartment_ptr_.count(name)) c.Child("name").Fail("a compartment named \"" + name + "\" already exists");
      compartment_ptr_[name] = c.pointer();
      const Node rs = c.Required("regions");
      const size_t nr = rs.ArraySize();
      if (nr == 0) rs.Fail("expected at least one region name");
      std::vector<std::string> names;
      for (size_t k = 0; k < nr; ++k) {
        const int r = RegionIndex(rs.At(k));
        if (std::count(names.begin(), names.end(), regions_[r].name))
          rs.At(k).Fail("region \"" + regions_[r].name + "\" is listed twice");
        names.push_back(regions_[r].name);
      }
      if (nr == 1)
        RequireClosed(regions_[RegionIndex(rs.At(0))], "it is the contour of compartment \"" + name + "\"");
      double tol = 1e-12;
      if (auto t = c.Optional("tolerance_relative")) tol = t->Positive();
      try {
        builder_.AddCompartment(name, names, tol);
        if (auto d = c.Optional("contents_density_kg_per_m3"))
          builder_.SetCompartmentContentsDensity(name, d->Positive());
      } catch (const sim::ModelError& e) {
        c.Fail(e.what());
      }
    }
  }

  // ---- element selections

  std::vector<sim::Index> ParseSelection(const Node& n) const {
    n.Keys({"region", "vertices", "within_sphere", "within_box", "above_z_m", "below_z_m"});
    if (n.json().empty()) n.Fail("an empty selection: give a region, vertices or a geometric filter");
    std::vector<sim::Index> candidates;
    int region = -1;
    if (auto r = n.Optional("region")) region = RegionIndex(*r);
    if (auto vs = n.Optional("vertices")) {
      if (region < 0) vs->Fail("vertex indices need a \"region\" (they are indices into its mesh)");
      const auto& elements = builder_.RegionElements(region);
      const size_t count = vs->ArraySize();
      if (count == 0) vs->Fail("expected at least one vertex index");
      for (size_t i = 0; i < count; ++i)
        candidates.push_back(elements[static_cast<size_t>(
            vs->At(i).Integer(0, static_cast<long long>(elements.size()) - 1))]);
    } else if (region >= 0) {
      candidates = builder_.RegionElements(region);
    } else {
      for (sim::Index e = 0; e < builder_.num_elements(); ++e) candidates.push_back(e);
    }
    // Geometric filters, on rest positions in metres; all given filters apply.
    std::vector<std::function<bool(const Eigen::Vector3d&)>> filters;
    if (auto s = n.Optional("within_sphere")) {
      s->Keys({"centre_m", "radius_m"});
      const Eigen::Vector3d c = s->Required("centre_m").Vector3();
      const double r = s->Required("radius_m").Positive();
      filters.push_back([c, r](const Eigen::Vector3d& p) { return (p - c).norm() <= r; });
    }
    if (auto b = n.Optional("within_box")) {
      b->Keys({"min_m", "max_m"});
      const Eigen::Vector3d lo = b->Required("min_m").Vector3();
      const Eigen::Vector3d hi = b->Required("max_m").Vector3();
      if ((lo.array() > hi.array()).any()) b->Fail("min_m must not exceed max_m in any coordinate");
      filters.push_back([lo, hi](const Eigen::Vector3d& p) {
        return (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
      });
    }
    if (auto a = n.Optional("above_z_m")) {
      const double z = a->Number();
      filters.push_back([z](const Eigen::Vector3d& p) { return p.z() >= z; });
    }
    if (auto a = n.Optional("below_z_m")) {
      const double z = a->Number();
      filters.push_back([z](const Eigen::Vector3d& p) { return p.z() <= z; });
    }
    std::set<sim::Index> chosen;
    for (sim::Index e : candidates) {
      bool ok = true;
      for (const auto& f : filters) ok = ok && f(builder_.Position(e));
      if (ok) chosen.insert(e);
    }
    if (chosen.empty()) n.Fail("the selection contains no element");
    return std::vector<sim::Index>(chosen.begin(), chosen.end());
  }

  std::string ItemName(const Node& item, const char* prefix, size_t i,
                       std::map<std::string, std::string>* pointers) {
    std::string name = std::string(prefix) + "_" + std::to_string(i);
    if (auto nn = item.Optional("name")) name = ParseName(*nn);
    if (pointers->count(name)) item.Fail("another item is already named \"" + name + "\"");
    (*pointers)[name] = item.pointer();
    return name;
  }

  // ---- loads

  void ParseLoads(const Node& n) {
    const size_t count = n.ArraySize();
    for (size_t i = 0; i < count; ++i) {
      const Node l = n.At(i);
      const std::string type = l.Required("type").String();
      if (type == "local_force") {
        l.Keys({"type", "name", "elements", "force_N", "total_force_N", "events"});
        sim::LocalForce f;
        f.name = ItemName(l, "load", i, &load_ptr_);
        f.elements = ParseSelection(l.Required("elements"));
        if (l.Has("force_N") == l.Has("total_force_N"))
          l.Fail("give exactly one of \"force_N\" (on each element) and \"total_force_N\" (shared equally)");
        if (auto fn = l.Optional("force_N")) f.force_N = fn->Vector3();
        if (auto fn = l.Optional("total_force_N"))
          f.force_N = fn->Vector3() / static_cast<double>(f.elements.size());
        if (auto e = l.Optional("events")) f.factor = ParseEvents(*e);
        builder_.AddLocalForce(std::move(f));
      } else if (type == "pressure") {
        l.Keys({"type", "name", "region", "pressure_Pa", "events"});
        const std::string name = ItemName(l, "load", i, &load_ptr_);
        const Node rn = l.Required("region");
        const int r = RegionIndex(rn);
        if (!regions_[r].closed)
          rn.Fail("a pressure load needs a closed surface; region \"" + regions_[r].name + "\" is not closed");
        const double p = l.Required("pressure_Pa").Number();
        sim::PiecewiseLinear factor = sim::PiecewiseLinear::Constant();
        if (auto e = l.Optional("events")) factor = ParseEvents(*e);
        builder_.AddPressureLoad(name, regions_[r].name, p, factor);
      } else if (type == "laf") {
        // Linear Actuator Forces F = -k (x - x_target) to fixed targets: each
        // selected element's rest position, or one given point.
        l.Keys({"type", "name", "elements", "k_N_per_m", "total_k_N_per_m", "target_m"});
        const std::string name = ItemName(l, "load", i, &load_ptr_);
        const std::vector<sim::Index> elements = ParseSelection(l.Required("elements"));
        if (l.Has("k_N_per_m") == l.Has("total_k_N_per_m"))
          l.Fail("give exactly one of \"k_N_per_m\" (each element) and \"total_k_N_per_m\" (shared equally)");
        double k = 0;
        if (auto kn = l.Optional("k_N_per_m")) k = kn->Number();
        if (auto kn = l.Optional("total_k_N_per_m")) k = kn->Number() / static_cast<double>(elements.size());
        if (!(k >= 0) || !std::isfinite(k))
          l.Child(l.Has("k_N_per_m") ? "k_N_per_m" : "total_k_N_per_m").Fail("must be finite and >= 0 (N/m)");
        std::optional<Eigen::Vector3d> target;
        if (auto tn = l.Optional("target_m")) target = tn->Vector3();
        for (sim::Index e : elements) {
          sim::LinearActuator<double> a;
          a.name = name;
          a.element = e;
          a.k_N_per_m = k;
          a.target_kind = sim::LinearActuator<double>::TargetKind::kFixedPoint;
          a.target_point_m = target ? *target : builder_.Position(e);
          builder_.AddActuator(std::move(a));
        }
      } else {
        l.Child("type").Fail("unknown load type \"" + type + "\" (expected local_force, pressure or laf)");
      }
    }
  }

  // ---- constraints

  void ParseConstraints(const Node& n) {
    const size_t count = n.ArraySize();
    for (size_t i = 0; i < count; ++i) {
      const Node c = n.At(i);
      const std::string type = c.Required("type").String();
      if (type == "fixed") {
        c.Keys({"type", "name", "elements"});
        ItemName(c, "constraint", i, &constraint_ptr_);
        builder_.Fix(ParseSelection(c.Required("elements")));
      } else if (type == "imposed_displacement") {
        c.Keys({"type", "name", "elements", "displacement_m", "events"});
        sim::ImposedDisplacement d;
        d.name = ItemName(c, "constraint", i, &constraint_ptr_);
        d.elements = ParseSelection(c.Required("elements"));
        d.displacement_m = c.Required("displacement_m").Vector3();
        if (auto e = c.Optional("events")) d.factor = ParseEvents(*e);
        builder_.AddImposedDisplacement(std::move(d));
      } else {
        c.Child("type").Fail("unknown constraint type \"" + type + "\" (expected fixed or imposed_displacement)");
      }
    }
  }

  // ---- joints, links, contacts

  // A region reference that must be a rigid region.
  const RegionEntry& RigidRegion(const Node& n) const {
    const RegionEntry& r = regions_[RegionIndex(n)];
    if (r.kind != sim::RegionKind::kRigid)
      n.Fail("a joint connects rigid regions; \"" + r.name + "\" is " + sim::RegionKindToString(r.kind));
    return r;
  }

  void ParseJoints(const Node& n) {
    const size_t count = n.ArraySize();
    for (size_t i = 0; i < count; ++i) {
      const Node j = n.At(i);
      j.Keys({"name", "type", "region_a", "region_b", "anchor_m", "axis"});
      const std::string name = ItemName(j, "joint", i, &joint_ptr_);
      const Node type = j.Required("type");
      const std::string a = RigidRegion(j.Required("region_a")).name;
      std::string b;  // empty: the world
      if (auto rb = j.Optional("region_b")) {
        b = RigidRegion(*rb).name;
        if (b == a) rb->Fail("a joint needs two different regions (omit region_b for the world)");
      }
      const Eigen::Vector3d anchor = j.Required("anchor_m").Vector3();
      try {
        if (type.String() == "ball") {
          if (auto ax = j.Optional("axis")) ax->Fail("a ball joint has no axis (use \"type\": \"hinge\")");
          builder_.AddBallJoint(name, a, b, anchor);
        } else if (type.String() == "hinge") {
          const Node ax = j.Required("axis");
          const Eigen::Vector3d axis = ax.Vector3();
          if (!(axis.norm() > 0)) ax.Fail("the hinge axis is zero");
          builder_.AddHingeJoint(name, a, b, anchor, axis);
        } else {
          type.Fail("unknown joint type \"" + type.String() + "\" (expected ball or hinge)");
        }
      } catch (const sim::ModelError& e) {
        j.Fail(e.what());
      }
    }
  }

  void ParseLinks(const Node& n) {
    const size_t count = n.ArraySize();
    for (size_t i = 0; i < count; ++i) {
      const Node l = n.At(i);
      l.Keys({"name", "region_a", "vertex_a", "region_b", "k_N_per_m", "rest_length_m"});
      const std::string name = ItemName(l, "link", i, &link_ptr_);
      const RegionEntry& a = regions_[RegionIndex(l.Required("region_a"))];
      const int vertex = static_cast<int>(
          l.Required("vertex_a").Integer(0, static_cast<long long>(a.mesh_m.V.rows()) - 1));
      const Node bn = l.Required("region_b");
      const RegionEntry& b = regions_[RegionIndex(bn)];
      if (b.name == a.name) bn.Fail("a link joins two different regions");
      const double k = l.Required("k_N_per_m").NonNegative();
      double rest = -1.0;  // the builder's "distance at rest"
      if (auto r = l.Optional("rest_length_m")) rest = r->NonNegative();
      try {
        builder_.AddElasticLink(name, a.name, vertex, b.name, k, rest);
      } catch (const sim::ModelError& e) {
        l.Fail(e.what());
      }
    }
  }

  void ParseContacts(const Node& n) {
    const size_t count = n.ArraySize();
    for (size_t i = 0; i < count; ++i) {
      const Node c = n.At(i);
      c.Keys({"name", "region_a", "region_b", "plane", "margin_m"});
      const std::string name = ItemName(c, "contact", i, &contact_ptr_);
      const RegionEntry& a = regions_[RegionIndex(c.Required("region_a"))];
      if (auto pn = c.Optional("plane")) {
        // A plane obstacle (a table, a floor) instead of a closed region_b.
        if (c.Has("region_b")) c.Child("region_b").Fail("a contact has either region_b or plane, not both");
        pn->Keys({"point_m", "normal"});
        const Eigen::Vector3d point = pn->Required("point_m").Vector3();
        const Node nn = pn->Required("normal");
        const Eigen::Vector3d normal = nn.Vector3();
        if (!(normal.norm() > 0)) nn.Fail("the plane's normal is zero");
        double margin = 0.0;
        if (auto m = c.Optional("margin_m")) margin = m->NonNegative();
        try {
          builder_.AddPlaneObstacle(name, a.name, point, normal, margin);
        } catch (const sim::ModelError& e) {
          c.Fail(e.what());
        }
        continue;
      }
      const Node bn = c.Required("region_b");
      const RegionEntry& b = regions_[RegionIndex(bn)];
      if (b.name == a.name) bn.Fail("a contact is between two different regions");
      if (!b.closed)
        bn.Fail("a contact needs region_b to be a closed surface; region \"" + b.name + "\" is not closed");
      double margin = 0.0;
      if (auto m = c.Optional("margin_m")) margin = m->NonNegative();
      try {
        builder_.AddContact(name, a.name, b.name, margin);
      } catch (const sim::ModelError& e) {
        c.Fail(e.what());
      }
    }
  }

  // ---- lungs with their own pressure (sim/include/respira/sim/lung.h)

  void ParseLungMechanics(const Node& n) {
    const size_t count = n.ArraySize();
    for (size_t i = 0; i < count; ++i) {
      const Node l = n.At(i);
      l.Keys({"region", "compliance_m3_per_Pa", "relaxation_volume_m3", "rest_pleural_pressure_Pa", "recoil_curve",
              "resistance_Pa_s_per_m3", "abdominal_compartment", "balanced_pleural_pressure_Pa"});
      const Node rn = l.Required("region");
      const RegionEntry& region = regions_[RegionIndex(rn)];
      if (!region.closed) rn.Fail("a lung needs a closed surface; region \"" + region.name + "\" is not closed");
      if (region.kind == sim::RegionKind::kRigid) rn.Fail("a lung cannot be a rigid region");
      lung_ptr_[region.name] = l.pointer();
      sim::LungMechanics<double> lung;
      std::optional<double> rest_pleural;
      if (auto c = l.Optional("recoil_curve")) {
        for (const char* key : {"compliance_m3_per_Pa", "relaxation_volume_m3", "rest_pleural_pressure_Pa"})
          if (l.Has(key)) l.Child(key).Fail(std::string("not allowed with recoil_curve (the curve is the recoil law)"));
        const size_t points = c->ArraySize();
        if (points < 2) c->Fail("expected at least 2 points [volume_m3, transpulmonary_pressure_Pa]");
        for (size_t k = 0; k < points; ++k) {
          const Node pt = c->At(k);
          if (pt.ArraySize() != 2) pt.Fail("expected [volume_m3, transpulmonary_pressure_Pa]");
          const double v = pt.At(0).Positive(), p = pt.At(1).Number();
          if (k > 0 && !(v > lung.curve_volume_m3.back())) pt.At(0).Fail("volumes must increase");
          if (k > 0 && !(p > lung.curve_pressure_Pa.back()))
            pt.At(1).Fail("pressures must increase with volume (a falling recoil is unstable)");
          lung.curve_volume_m3.push_back(v);
          lung.curve_pressure_Pa.push_back(p);
        }
      } else {
        lung.compliance_m3_per_Pa = l.Required("compliance_m3_per_Pa").Positive();
        const bool v0 = l.Has("relaxation_volume_m3"), prest = l.Has("rest_pleural_pressure_Pa");
        if (v0 == prest) l.Fail("exactly one of relaxation_volume_m3 and rest_pleural_pressure_Pa is required");
        if (v0) lung.relaxation_volume_m3 = l.Child("relaxation_volume_m3").Positive();
        if (prest) rest_pleural = l.Child("rest_pleural_pressure_Pa").Number();
      }
      lung.resistance_Pa_s_per_m3 = l.Required("resistance_Pa_s_per_m3").NonNegative();
      if (auto b = l.Optional("balanced_pleural_pressure_Pa")) lung.balanced_pleural_pressure_Pa = b->Number();
      std::string abdomen;
      if (auto a = l.Optional("abdominal_compartment")) {
        abdomen = a->String();
        if (!compartment_ptr_.count(abdomen)) a->Fail("no compartment named \"" + abdomen + "\"");
      }
      try {
        builder_.AddLungMechanics(region.name, lung, abdomen, rest_pleural);
      } catch (const sim::ModelError& e) {
        l.Fail(e.what());
      }
    }
  }

  // ---- monitors

  void ParseMonitors(const Node& n, sim::SimulationOptions* options) {
    n.Keys({"track", "rigid_volumes"});
    if (auto r = n.Optional("rigid_volumes")) options->monitor_rigid_volumes = r->Bool();
    auto track = n.Optional("track");
    if (!track) return;
    const size_t count = track->ArraySize();
    for (size_t i = 0; i < count; ++i) {
      const Node t = track->At(i);
      t.Keys({"name", "region", "vertex", "nearest_to_m"});
      const std::string name = ParseName(t.Required("name"));
      if (tracked_ptr_.count(name)) t.Child("name").Fail("another tracked element is named \"" + name + "\"");
      tracked_ptr_[name] = t.pointer();
      int region = -1;
      if (auto r = t.Optional("region")) region = RegionIndex(*r);
      if (t.Has("vertex") == t.Has("nearest_to_m")) t.Fail("give exactly one of \"vertex\" and \"nearest_to_m\"");
      sim::Index element = -1;
      if (auto v = t.Optional("vertex")) {
        if (region < 0) v->Fail("a vertex index needs a \"region\" (it is an index into its mesh)");
        const auto& elements = builder_.RegionElements(region);
        element = elements[static_cast<size_t>(v->Integer(0, static_cast<long long>(elements.size()) - 1))];
      } else {
        const Eigen::Vector3d p = t.Child("nearest_to_m").Vector3();
        double best = std::numeric_limits<double>::infinity();
        auto consider = [&](sim::Index e) {
          const double d = (builder_.Position(e) - p).squaredNorm();
          if (d < best || (d == best && e < element)) {
            best = d;
            element = e;
          }
        };
        if (region >= 0)
          for (sim::Index e : builder_.RegionElements(region)) consider(e);
        else
          for (sim::Index e = 0; e < builder_.num_elements(); ++e) consider(e);
      }
      builder_.Track(name, element);
    }
  }

  // sim::ModelError messages start with "region 'x'", "compartment 'x'",
  // "local force 'x'", ...: map them to the JSON item.
  std::string PointerForModelError(const std::string& message) const {
    auto quoted = [&](const std::string& prefix) -> std::optional<std::string> {
      if (message.rfind(prefix + " '", 0) != 0) return std::nullopt;
      const size_t b = prefix.size() + 2, e = message.find('\'', b);
      if (e == std::string::npos) return std::nullopt;
      return message.substr(b, e - b);
    };
    if (auto n = quoted("region"))
      for (const RegionEntry& r : regions_)
        if (r.name == *n) return r.pointer;
    if (auto n = quoted("muscle"))
      for (const RegionEntry& r : regions_)
        if (r.name == *n) return r.pointer + "/contraction";
    const std::pair<const char*, const std::map<std::string, std::string>*> maps[] = {
        {"compartment", &compartment_ptr_}, {"local force", &load_ptr_},      {"pressure load", &load_ptr_},
        {"imposed displacement", &constraint_ptr_}, {"tracked element", &tracked_ptr_},
        {"joint", &joint_ptr_}, {"link", &link_ptr_}, {"contact", &contact_ptr_}, {"lung", &lung_ptr_}};
    for (const auto& [prefix, map] : maps)
      if (auto n = quoted(prefix)) {
        auto it = map->find(*n);
        if (it != map->end()) return it->second;
      }
    return "(model)";
  }

  std::string file_;
  fs::path base_dir_;
  sim::ModelBuilder builder_;
  std::vector<RegionEntry> regions_;
  std::map<std::string, std::string> compartment_ptr_, load_ptr_, constraint_ptr_, tracked_ptr_, joint_ptr_,
      link_ptr_, contact_ptr_, lung_ptr_;
  // Names followed by layers, with the pointer of the reference.
  std::vector<std::pair<std::string, std::string>> pending_follows_;
};


}  // namespace

Scene ParseScene(const std::string& json_text, const std::string& name, const std::string& base_dir) {
  const Json j = strict_json::ParseJson(json_text, name);
  SceneParser parser(name, fs::path(base_dir));
  return parser.Parse(j);
}

Scene LoadScene(const std::string& path) {
  const std::string text = ReadFileToString(path, std::size_t(256) << 20);
  fs::path base = fs::path(path).parent_path();
  return ParseScene(text, path, base.string());
}

}  // namespace respira::data_io
