// glTF IO benchmark: read_scene, write_scene to .glb and .gltf, unchanged and
// with every position moved (accessors rewritten), on the files given.
//
//   bench_gltf_io [--runs N] [--out docs/benchmarks/gltf_io.md] FILE.gltf|FILE.glb...
//
// Prints a table and writes it as Markdown (medians of N runs, wall-clock).

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "fairmesh/core/version.hpp"
#include "huge_pages.hpp"

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double median_seconds(int runs, const std::function<void()>& body) {
  std::vector<double> t;
  for (int i = 0; i < runs; ++i) {
    const auto a = Clock::now();
    body();
    t.push_back(std::chrono::duration<double>(Clock::now() - a).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown CPU";
}

std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string one;
  in >> one;
  return one.empty() ? std::string("unknown") : one;
}

std::string ms(double s) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(1);
  o << s * 1000.0;
  return o.str();
}

}  // namespace

int main(int argc, char** argv) {
  fairmesh::tools::tune_malloc(argv);
  int runs = 5;
  std::string out_path = "docs/benchmarks/gltf_io.md";
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--runs" && i + 1 < argc) {
      runs = std::max(1, std::stoi(argv[++i]));
    } else if (a == "--out" && i + 1 < argc) {
      out_path = argv[++i];
    } else if (a == "-h" || a == "--help") {
      std::cout << "usage: bench_gltf_io [--runs N] [--out FILE.md] FILE.gltf|FILE.glb...\n";
      return 0;
    } else {
      files.push_back(a);
    }
  }
  if (files.empty()) {
    std::cerr << "bench_gltf_io: give at least one .gltf or .glb file\n";
    return 1;
  }
  const fs::path tmp = fs::temp_directory_path() / "fairmesh_bench_gltf_io";
  fs::create_directories(tmp);
  std::ostringstream md;
  md << "# glTF IO benchmark\n\n"
     << "Written by `tools/bench/bench_gltf_io.cpp` (`bench_gltf_io --runs " << runs
     << " FILE...`). Median of " << runs << " runs, wall-clock milliseconds, one thread.\n\n"
     << "- machine: " << cpu_model() << ", " << std::thread::hardware_concurrency()
     << " hardware threads (shared with other jobs; 1-minute load average " << load_average()
     << " at the start)\n"
     << "- compiler: GCC " << __VERSION__ << ", fairmesh " << fairmesh::version_string
#ifdef NDEBUG
     << ", release build\n"
#else
     << ", debug build\n"
#endif
     << "- \"moved\": every POSITION value changed, so every POSITION accessor is rewritten "
        "(in place) and its old bufferView dropped.\n\n"
     << "| file | size | meshes / primitives / vertices / triangles | read | write .glb | "
        "write .gltf+.bin | write .glb, moved | read + write .glb |\n"
     << "|---|---|---|---|---|---|---|---|\n";
  try {
    for (const std::string& file : files) {
      fairmesh::Scene scene;
      const double read = median_seconds(runs, [&] { scene = fairmesh::read_scene(file); });
      std::size_t prims = 0, verts = 0, tris = 0;
      for (const auto& m : scene.meshes)
        for (const auto& p : m.primitives) {
          ++prims;
          verts += p.vertex_count();
          tris += p.face_count();
        }
      const double glb =
          median_seconds(runs, [&] { fairmesh::write_scene(scene, tmp / "out.glb"); });
      const double gltf =
          median_seconds(runs, [&] { fairmesh::write_scene(scene, tmp / "out.gltf"); });
      fairmesh::Scene moved = scene;
      for (auto& m : moved.meshes)
        for (auto& p : m.primitives)
          if (auto* pos = p.find("POSITION"))
            for (double& v : pos->values) v = v * 1.001 + 0.01;
      const double glb_moved =
          median_seconds(runs, [&] { fairmesh::write_scene(moved, tmp / "moved.glb"); });
      std::ostringstream row;
      row << "| " << fs::path(file).filename().string() << " | "
          << (fs::file_size(file) + 512) / 1024 << " KiB | " << scene.meshes.size() << " / "
          << prims << " / " << verts << " / " << tris << " | " << ms(read) << " | " << ms(glb)
          << " | " << ms(gltf) << " | " << ms(glb_moved) << " | " << ms(read + glb) << " |\n";
      std::cout << row.str();
      md << row.str();
    }
  } catch (const fairmesh::Error& e) {
    std::cerr << "bench_gltf_io: " << e.what() << "\n";
    return 2;
  }
  fs::remove_all(tmp);
  if (fs::path(out_path).has_parent_path())
    fs::create_directories(fs::path(out_path).parent_path());
  std::ofstream(out_path) << md.str();
  std::cout << "wrote " << out_path << "\n";
  return 0;
}
