// Mesh-file IO benchmark: fairmesh's readers and writers, welding and topology
// analysis against OpenMesh's reader, on the files given on the command line.
//
//   bench_io [--runs N] [--out docs/benchmarks/io.md] FILE...
//
// Prints a table per file and writes it as Markdown (medians of N runs; the
// machine, compiler and build type are noted).

#include <algorithm>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "fairmesh/io/io.hpp"
#include "fairmesh/core/mesh.hpp"
#include "fairmesh/scene/topology.hpp"
#include "fairmesh/core/version.hpp"
#include "fairmesh/scene/weld.hpp"
#include "huge_pages.hpp"

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double cpu_now() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec) * 1e-9;
}

double last_cpu = 0;  // median CPU time of the last median_seconds() call

/// Median wall-clock seconds of `runs` calls; the median CPU time goes to last_cpu.
double median_seconds(int runs, const std::function<void()>& body) {
  std::vector<double> t, c;
  for (int i = 0; i < runs; ++i) {
    const double c0 = cpu_now();
    const auto a = Clock::now();
    body();
    t.push_back(std::chrono::duration<double>(Clock::now() - a).count());
    c.push_back(cpu_now() - c0);
  }
  std::sort(t.begin(), t.end());
  std::sort(c.begin(), c.end());
  last_cpu = c[c.size() / 2];
  return t[t.size() / 2];
}

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown CPU";
}

std::string ms(double s) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(s < 0.1 ? 1 : 0);
  o << s * 1000.0 << " ms";
  return o.str();
}

struct Row {
  std::string what;
  double seconds;
  std::string note;
  double cpu = last_cpu;
};

}  // namespace

int main(int argc, char** argv) {
  fairmesh::tools::tune_malloc(argv);
  int runs = 5;
  std::string out_path = "docs/benchmarks/io.md";
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--runs" && i + 1 < argc)
      runs = std::max(1, std::stoi(argv[++i]));
    else if (a == "--out" && i + 1 < argc)
      out_path = argv[++i];
    else if (a == "-h" || a == "--help") {
      std::cout << "usage: bench_io [--runs N] [--out FILE.md] MESHFILE...\n";
      return 0;
    } else
      files.push_back(a);
  }
  if (files.empty()) {
    std::cerr << "bench_io: give at least one mesh file (e.g. the 437k-vertex ASCII dragon)\n";
    return 1;
  }
  std::ostringstream md;
  md << "# Mesh-file IO benchmark\n\n"
     << "Written by `tools/bench/bench_io.cpp` (`build/release/tools/bench/bench_io --runs " << runs
     << " FILE...`). Median of " << runs
     << " runs per row, wall-clock and process CPU time, one thread; "
        "the machine is shared, so CPU time is the steadier figure.\n\n"
     << "- machine: " << cpu_model() << ", " << std::thread::hardware_concurrency()
     << " hardware threads (shared with other jobs)\n"
     << "- compiler: GCC " << __VERSION__ << ", fairmesh " << fairmesh::version_string
#ifdef NDEBUG
     << ", release build\n"
#else
     << ", debug build\n"
#endif
     << "- OpenMesh's row is `OpenMesh::IO::read_mesh` into the same TriMesh type (double "
        "points); it builds the halfedge structure, so compare it with \"read + weld\".\n\n";

  fairmesh::ReadOptions ropt;
  const fs::path tmp_dir = fs::temp_directory_path() / "fairmesh_bench_io";
  fs::create_directories(tmp_dir);
  for (const std::string& file : files) {
    std::vector<Row> rows;
    fairmesh::Scene scene;
    const auto size = fs::file_size(file);
    rows.push_back({"fairmesh read_scene",
                    median_seconds(runs, [&] { scene = fairmesh::read_scene(file, ropt); }), ""});
    const auto& prim = scene.meshes.at(0).primitives.at(0);
    const std::size_t nv = prim.vertex_count(), nf = prim.face_count();
    fairmesh::WeldedMesh welded;
    rows.push_back({"fairmesh weld",
                    median_seconds(runs, [&] { welded = fairmesh::weld(scene.meshes[0]); }), ""});
    rows.push_back({"fairmesh read + weld (TriMesh)", rows[0].seconds + rows[1].seconds,
                    "sum of the two rows above", rows[0].cpu + rows[1].cpu});
    fairmesh::TopologyReport topo;
    rows.push_back({"fairmesh analyze_topology",
                    median_seconds(runs, [&] { topo = fairmesh::analyze_topology(welded); }), ""});
    {
      fairmesh::TriMesh om;
      std::string omfile = file;
      if (omfile.size() > 3 && omfile.substr(omfile.size() - 3) == ".gz") omfile.clear();
      if (!omfile.empty()) {
        OpenMesh::IO::Options o;
        bool ok = true;
        const double t = median_seconds(runs, [&] {
          om.clear();
          ok = OpenMesh::IO::read_mesh(om, omfile, o) && ok;
        });
        std::ostringstream note;
        note << om.n_vertices() << " V / " << om.n_faces() << " F"
             << (ok ? "" : " (read_mesh failed)");
        rows.push_back({"OpenMesh read_mesh (TriMesh)", t, note.str()});
      }
    }
    for (const auto& [ext, binary] : std::vector<std::pair<std::string, bool>>{
             {".ply", true}, {".ply", false}, {".obj", false}, {".stl", true}}) {
      const fs::path out = tmp_dir / ("out" + std::string(binary ? "_bin" : "_ascii") + ext);
      fairmesh::Scene copy = scene;
      copy.source_path.clear();
      const double tw =
          median_seconds(runs, [&] { fairmesh::write_scene(copy, out, {.binary = binary}); });
      const std::string label =
          ext.substr(1) + (ext == ".obj" ? "" : (binary ? " binary" : " ascii"));
      std::ostringstream note;
      note << fs::file_size(out) / 1000000.0 << " MB";
      rows.push_back({"fairmesh write " + label, tw, note.str()});
      fairmesh::Scene back;
      rows.push_back({"fairmesh read " + label,
                      median_seconds(runs, [&] { back = fairmesh::read_scene(out, ropt); }), ""});
      if (ext != ".stl") {
        fairmesh::TriMesh om;
        OpenMesh::IO::Options o;
        if (binary) o += OpenMesh::IO::Options::Binary;
        const double t = median_seconds(runs, [&] {
          om.clear();
          OpenMesh::IO::read_mesh(om, out.string(), o);
        });
        rows.push_back({"OpenMesh read_mesh " + label, t, ""});
      }
      fs::remove(out);
    }

    std::ostringstream head;
    head << "## " << fs::path(file).filename().string() << "\n\n"
         << size / 1000000.0 << " MB, " << nv << " vertices, " << nf
         << " faces; welded: " << welded.stats.welded_vertices << " vertices, "
         << welded.mesh.n_faces() << " faces (" << welded.stats.degenerate_faces
         << " degenerate and " << welded.stats.duplicate_faces << " duplicate dropped, "
         << welded.stats.nonmanifold_splits << " non-manifold splits); " << topo.components.size()
         << " components, " << topo.boundary_loops << " boundary loops.\n\n"
         << "| step | wall (median) | CPU (median) | note |\n|---|---:|---:|---|\n";
    std::cout << "\n" << head.str();
    md << head.str();
    for (const Row& r : rows) {
      std::ostringstream line;
      line << "| " << r.what << " | " << ms(r.seconds) << " | " << ms(r.cpu) << " | " << r.note
           << " |\n";
      std::cout << line.str();
      md << line.str();
    }
    md << "\n";
  }
  fs::remove_all(tmp_dir);
  if (!out_path.empty()) {
    fs::create_directories(fs::path(out_path).parent_path().empty()
                               ? fs::path(".")
                               : fs::path(out_path).parent_path());
    std::ofstream o(out_path);
    o << md.str();
    std::cout << "\nwrote " << out_path << "\n";
  }
  return 0;
}
