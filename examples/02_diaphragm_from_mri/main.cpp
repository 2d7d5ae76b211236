// Example 2: read a label map (NIfTI), extract the diaphragm dome (the upper
// surface of the liver where the lung lies above it) and write it as a mesh.
//   build/examples/example_02_diaphragm_from_mri tests/data/thorax/example_seg.nii.gz dome.vtp
#include <cstdio>
#include <exception>

#include "respira/data_io/diaphragm.h"
#include "respira/data_io/mesh_io.h"
#include "respira/data_io/nifti.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s LABELS.nii.gz OUT.vtp|.ply\n", argv[0]);
    return 2;
  }
  try {
    using namespace respira::data_io;
    std::vector<std::string> warnings;
    const Volume labels = ReadNifti(argv[1], NiftiReadOptions{}, &warnings);  // RAS, metres
    for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
    DiaphragmOptions options;
    options.lung_labels = {14};    // TotalSegmentator: right lower lobe
    options.abdomen_labels = {5};  // liver
    const std::vector<DiaphragmPhase> phases = ExtractDiaphragm(labels, options, argv[1]);
    const DiaphragmPhase& dome = phases.front();
    std::printf("dome: %lld triangles, %.1f cm^2, apex at S = %.1f mm (RAS)\n",
                static_cast<long long>(dome.triangles), dome.area_m2 * 1e4, dome.apex_height_m * 1e3);
    WriteMesh(argv[2], dome.surface);  // metres
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
