// bullet_liver: Bullet's classic soft body (btSoftRigidDynamicsWorld) on a tetrahedralised organ
// dropped on a table; the reference of ./scripts/bench's "organ solver vs Bullet" rows.
//
//   bullet_liver BASE [--scale S] [--density RHO] [--gap G] [--duration T] [--dt DT]
//                [--klst K] [--piterations N] [--kvc K] [--margin M]
//
// BASE names tetgen's output BASE.node, BASE.ele, BASE.face (tetgen -pq1.414Y ...; this program
// only reads the files, it does not link tetgen). Coordinates are multiplied by S (default 1e-3:
// millimetres to metres). One soft body: the mesh's nodes, a link per tetrahedron edge, the
// tetrahedra (for setVolumeMass: mass = RHO x the tetrahedra's volume) and the boundary faces.
// Material kLST (0.9), piterations (10) position iterations, the volume term kVC (20) with
// setPose(volume = true, frame = false). The table is a static box (1 m thick, 2 m wide: its SDF
// is linear inside Bullet's 0.25 m voxels) whose top is G (5 mm) below the lowest node. Gravity
// -9.81 m/s^2 along z. stepSimulation(DT, 1, DT) with DT = 1/600 s: one internal step per call
// (counted by the internal tick callback), T = 1 s simulated, on the calling thread.
//
// Prints "key value" lines: nodes, tetrahedra, links, faces, steps, wall_s (the stepping loop
// only), cpu_s (its CPU time), steps_per_s, rtf (simulated s per wall s), volume0 and volume [m^3]
// (sum of the tetrahedra), volume_ratio, surface_volume_ratio (the boundary faces, divergence
// theorem), height0 and height [m] (z extent of the nodes), height_ratio.
#include <BulletSoftBody/btDefaultSoftBodySolver.h>
#include <BulletSoftBody/btSoftBody.h>
#include <BulletSoftBody/btSoftBodyRigidBodyCollisionConfiguration.h>
#include <BulletSoftBody/btSoftRigidDynamicsWorld.h>
#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace {

// Data lines of a tetgen file (comments after '#' and blank lines dropped).
std::vector<std::vector<double>> readTable(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::vector<std::vector<double>> rows;
  for (std::string line; std::getline(in, line);) {
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    std::istringstream s(line);
    std::vector<double> row;
    for (double v; s >> v;) row.push_back(v);
    if (!row.empty()) rows.push_back(row);
  }
  if (rows.empty()) throw std::runtime_error(path + ": empty");
  return rows;
}

struct TetMesh {
  std::vector<btVector3> nodes;
  std::vector<std::array<int, 4>> tets;
  std::vector<std::array<int, 3>> faces;
};

TetMesh readTetgen(const std::string& base, double scale) {
  TetMesh m;
  const auto node = readTable(base + ".node");
  const int n = static_cast<int>(node[0][0]);
  if (static_cast<int>(node.size()) < n + 1) throw std::runtime_error(base + ".node: truncated");
  const int first = static_cast<int>(node[1][0]);  // tetgen numbers from 0 or 1, as its input
  for (int i = 0; i < n; ++i) {
    const auto& r = node[i + 1];
    m.nodes.emplace_back(btScalar(r[1] * scale), btScalar(r[2] * scale), btScalar(r[3] * scale));
  }
  auto index = [&](double v, const std::string& f) {
    const int i = static_cast<int>(v) - first;
    if (i < 0 || i >= n) throw std::runtime_error(f + ": node index out of range");
    return i;
  };
  const auto ele = readTable(base + ".ele");
  for (std::size_t k = 1; k < ele.size(); ++k) {
    const auto& r = ele[k];
    if (r.size() < 5) throw std::runtime_error(base + ".ele: short line");
    m.tets.push_back(
        {index(r[1], "ele"), index(r[2], "ele"), index(r[3], "ele"), index(r[4], "ele")});
  }
  const auto face = readTable(base + ".face");
  for (std::size_t k = 1; k < face.size(); ++k) {
    const auto& r = face[k];
    if (r.size() < 4) throw std::runtime_error(base + ".face: short line");
    m.faces.push_back({index(r[1], "face"), index(r[2], "face"), index(r[3], "face")});
  }
  return m;
}

double tetVolume(const btSoftBody& sb) {
  double v = 0.0;
  for (int i = 0; i < sb.m_tetras.size(); ++i) {
    const auto& t = sb.m_tetras[i];
    const btVector3 a = t.m_n[1]->m_x - t.m_n[0]->m_x, b = t.m_n[2]->m_x - t.m_n[0]->m_x,
                    c = t.m_n[3]->m_x - t.m_n[0]->m_x;
    v += std::abs(static_cast<double>(a.dot(b.cross(c)))) / 6.0;
  }
  return v;
}

double surfaceVolume(const btSoftBody& sb) {
  double v = 0.0;
  for (int i = 0; i < sb.m_faces.size(); ++i) {
    const auto& f = sb.m_faces[i];
    v += static_cast<double>(f.m_n[0]->m_x.dot(f.m_n[1]->m_x.cross(f.m_n[2]->m_x))) / 6.0;
  }
  return std::abs(v);
}

std::pair<double, double> zRange(const btSoftBody& sb) {
  double lo = 1e30, hi = -1e30;
  for (int i = 0; i < sb.m_nodes.size(); ++i) {
    lo = std::min(lo, static_cast<double>(sb.m_nodes[i].m_x.z()));
    hi = std::max(hi, static_cast<double>(sb.m_nodes[i].m_x.z()));
  }
  return {lo, hi};
}

void countTick(btDynamicsWorld* world, btScalar) {
  ++*static_cast<long*>(world->getWorldUserInfo());
}

int run(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help") {
    std::cerr << "usage: bullet_liver BASE [--scale S] [--density RHO] [--gap G] [--duration T]\n"
                 "                    [--dt DT] [--klst K] [--piterations N] [--kvc K] "
                 "[--margin M]\n";
    return 2;
  }
  const std::string base = argv[1];
  double scale = 1e-3, density = 1060.0, gap = 0.005, duration = 1.0, dt = 1.0 / 600.0;
  double klst = 0.9, kvc = 20.0, margin = 0.002;
  int piterations = 10;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) throw std::runtime_error(a + ": missing value");
    const double v = std::atof(argv[++i]);
    if (a == "--scale")
      scale = v;
    else if (a == "--density")
      density = v;
    else if (a == "--gap")
      gap = v;
    else if (a == "--duration")
      duration = v;
    else if (a == "--dt")
      dt = v;
    else if (a == "--klst")
      klst = v;
    else if (a == "--piterations")
      piterations = static_cast<int>(v);
    else if (a == "--kvc")
      kvc = v;
    else if (a == "--margin")
      margin = v;
    else
      throw std::runtime_error("unknown option " + a);
  }
  const TetMesh mesh = readTetgen(base, scale);

  btSoftBodyRigidBodyCollisionConfiguration config;
  btCollisionDispatcher dispatcher(&config);
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDefaultSoftBodySolver soft_solver;
  btSoftRigidDynamicsWorld world(&dispatcher, &broadphase, &solver, &config, &soft_solver);
  const btVector3 gravity(0, 0, btScalar(-9.81));
  world.setGravity(gravity);
  btSoftBodyWorldInfo& info = world.getWorldInfo();
  info.m_gravity = gravity;
  info.m_sparsesdf.Initialize();

  btSoftBody* body =
      new btSoftBody(&info, static_cast<int>(mesh.nodes.size()), mesh.nodes.data(), nullptr);
  std::set<std::pair<int, int>> edges;
  for (const auto& t : mesh.tets) {
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b) edges.emplace(std::min(t[a], t[b]), std::max(t[a], t[b]));
    body->appendTetra(t[0], t[1], t[2], t[3]);
  }
  for (const auto& e : edges) body->appendLink(e.first, e.second);
  for (const auto& f : mesh.faces) body->appendFace(f[0], f[1], f[2]);
  body->m_materials[0]->m_kLST = btScalar(klst);
  body->m_cfg.piterations = piterations;
  body->m_cfg.kVC = btScalar(kvc);
  body->getCollisionShape()->setMargin(btScalar(margin));
  body->setVolumeMass(btScalar(density * tetVolume(*body)));
  body->setPose(true, false);
  world.addSoftBody(body);

  const auto [z_lo, z_hi] = zRange(*body);
  const double half_thickness = 0.5;
  btBoxShape table_shape(btVector3(1, 1, btScalar(half_thickness)));
  btTransform pose;
  pose.setIdentity();
  pose.setOrigin(btVector3(0, 0, btScalar(z_lo - gap - half_thickness)));
  btDefaultMotionState motion(pose);
  btRigidBody table(btRigidBody::btRigidBodyConstructionInfo(0, &motion, &table_shape));
  world.addRigidBody(&table);

  long ticks = 0;
  world.setInternalTickCallback(countTick, &ticks);
  const double v0 = tetVolume(*body), s0 = surfaceVolume(*body), h0 = z_hi - z_lo;
  const long calls = std::lround(duration / dt);
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t cpu0 = std::clock();
  for (long i = 0; i < calls; ++i) world.stepSimulation(btScalar(dt), 1, btScalar(dt));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double cpu = static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC;
  const auto [z1_lo, z1_hi] = zRange(*body);
  const double v1 = tetVolume(*body), s1 = surfaceVolume(*body);
  bool finite = true;
  for (int i = 0; i < body->m_nodes.size(); ++i)
    finite = finite && std::isfinite(static_cast<double>(body->m_nodes[i].m_x.length2()));

  std::printf("nodes %zu\ntetrahedra %zu\nlinks %zu\nfaces %zu\n", mesh.nodes.size(),
              mesh.tets.size(), edges.size(), mesh.faces.size());
  std::printf("steps %ld\nsimulated_s %.6g\nwall_s %.6g\ncpu_s %.6g\nsteps_per_s %.6g\nrtf %.6g\n",
              ticks, ticks * dt, wall, cpu, ticks / wall, ticks * dt / wall);
  std::printf("volume0 %.9g\nvolume %.9g\nvolume_ratio %.6f\nsurface_volume_ratio %.6f\n", v0, v1,
              v1 / v0, s1 / s0);
  std::printf("height0 %.6g\nheight %.6g\nheight_ratio %.6f\nfinite %d\n", h0, z1_hi - z1_lo,
              (z1_hi - z1_lo) / h0, finite ? 1 : 0);
  world.removeSoftBody(body);
  delete body;
  world.removeRigidBody(&table);
  return finite ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "bullet_liver: " << e.what() << "\n";
    return 1;
  }
}
