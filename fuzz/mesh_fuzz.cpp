// Fuzz target: mesh loading and validation (core/mesh/mesh_io.hpp, mesh_validation.hpp,
// mesh_boundary.hpp). The bytes go to a temporary file whose extension is chosen by the first
// byte (.stl, .obj, .ply, .off: the loader is file based, as in the node and the tool), then
// loadMesh + MeshBoundary + a few queries. Only typed errors are allowed; an accepted boundary
// gives finite distances.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>

#include "fuzz_common.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/mesh/mesh_boundary.hpp"

namespace core = particle_organ_model::core;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1 || size > (1u << 18)) return 0;
  static const char* kExt[] = {".stl", ".obj", ".ply", ".off"};
  const std::string path = "/tmp/pom_mesh_fuzz_" + std::to_string(getpid()) + kExt[data[0] % 4];
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data) + 1, static_cast<std::streamsize>(size - 1));
  }
  core::MeshLoadOptions options;
  options.read.max_triangles = 20000;
  try {
    const auto boundary = core::MeshBoundary::load(path, options);
    const core::Aabb box = boundary->bounds();
    POM_FUZZ_CHECK(box.min.allFinite() && box.max.allFinite());
    POM_FUZZ_CHECK(std::isfinite(boundary->volume()));
    for (const core::Vec3& p : {box.center(), core::Vec3(box.max + core::Vec3::Ones()), box.min}) {
      POM_FUZZ_CHECK(std::isfinite(boundary->signedDistance(p)));
      (void)boundary->inside(p);
    }
  } catch (const core::Error&) {
  }
  std::remove(path.c_str());
  return 0;
}
