#pragma once
// LazyDecimaterT: OpenMesh's DecimaterT (a heap of vertices keyed by the
// priority of their best halfedge collapse; pop, re-check, collapse, re-heap
// the one-ring) making the same collapses in the same order, with a cheaper
// search for a vertex's best collapse.
//
// DecimaterT::heap_vertex runs, for every outgoing halfedge, the topology test
// (is_collapse_legal), every binary module and then the priority module, and
// keeps the first legal halfedge of smallest priority. Only a halfedge whose
// priority beats the best one found so far can become the target, so this
// version evaluates the priority first and runs the topology test and the
// binary modules only for those (about 2.5 of 6 halfedges instead of all):
// the target, its priority and hence the heap and every collapse are the same.
// Requirements (met by simplify's modules): the priority module's
// collapse_priority has no side effects and may be called on any halfedge of
// a live vertex; binary modules' collapse_priority has no lasting side
// effects (ModNormalFlippingT moves v0 and moves it back).

#include <OpenMesh/Tools/Decimater/BaseDecimaterT.hh>
#include <OpenMesh/Tools/Utils/HeapT.hh>
#include <cfloat>
#include <cstddef>
#include <vector>

namespace fairmesh::detail {

template <class MeshT>
class LazyDecimaterT : public OpenMesh::Decimater::BaseDecimaterT<MeshT> {
 public:
  using Base = OpenMesh::Decimater::BaseDecimaterT<MeshT>;
  using CollapseInfo = typename Base::CollapseInfo;
  using Module = typename Base::Module;
  using VertexHandle = typename MeshT::VertexHandle;
  using HalfedgeHandle = typename MeshT::HalfedgeHandle;

  explicit LazyDecimaterT(MeshT& mesh) : Base(mesh), mesh_(mesh) {
    mesh_.add_property(target_);
    mesh_.add_property(priority_);
    mesh_.add_property(heap_position_);
  }
  ~LazyDecimaterT() override {
    mesh_.remove_property(target_);
    mesh_.remove_property(priority_);
    mesh_.remove_property(heap_position_);
  }

  /// BaseDecimaterT::add, remembering the module (the base keeps its lists private).
  template <class M>
  bool add(OpenMesh::Decimater::ModHandleT<M>& handle) {
    if (!Base::add(handle)) return false;
    modules_.push_back(&Base::module(handle));
    return true;
  }

  /// BaseDecimaterT::initialize, then the same split into the priority module
  /// (the only non-binary one, else the one named "Quadric") and the binary
  /// ones (in the order they were added).
  bool initialize() {
    if (!Base::initialize()) return false;
    Module* quadric = nullptr;
    priority_module_ = nullptr;
    for (Module* m : modules_) {
      if (m->name() == "Quadric") quadric = m;
      if (!m->is_binary()) priority_module_ = m;
    }
    if (!priority_module_) priority_module_ = quadric;
    binary_modules_.clear();
    for (Module* m : modules_)
      if (m != priority_module_) binary_modules_.push_back(m);
    return true;
  }

  /// DecimaterT::decimate: at most `collapses` collapses (0: as many as there
  /// are vertices), while legal ones remain.
  std::size_t decimate(std::size_t collapses) {
    if (!this->is_initialized()) return 0;
    if (collapses == 0) collapses = mesh_.n_vertices();
    return run([&](std::size_t done, std::size_t, std::size_t) { return done < collapses; });
  }

  /// DecimaterT::decimate_to_faces: collapses until at most `vertices`
  /// vertices or `faces` faces are left (counting the deleted elements still in
  /// the mesh, as OpenMesh does) or no legal collapse remains.
  std::size_t decimate_to_faces(std::size_t vertices, std::size_t faces) {
    if (!this->is_initialized()) return 0;
    if (vertices >= mesh_.n_vertices() || faces >= mesh_.n_faces()) return 0;
    return run(
        [&](std::size_t, std::size_t nv, std::size_t nf) { return vertices < nv && faces < nf; });
  }

 private:
  class HeapInterface {
   public:
    HeapInterface(MeshT& mesh, OpenMesh::VPropHandleT<float> priority,
                  OpenMesh::VPropHandleT<int> position)
        : mesh_(mesh), priority_(priority), position_(position) {}
    bool less(VertexHandle a, VertexHandle b) {
      return mesh_.property(priority_, a) < mesh_.property(priority_, b);
    }
    bool greater(VertexHandle a, VertexHandle b) {
      return mesh_.property(priority_, a) > mesh_.property(priority_, b);
    }
    int get_heap_position(VertexHandle v) { return mesh_.property(position_, v); }
    void set_heap_position(VertexHandle v, int p) { mesh_.property(position_, v) = p; }

   private:
    MeshT& mesh_;
    OpenMesh::VPropHandleT<float> priority_;
    OpenMesh::VPropHandleT<int> position_;
  };
  using Heap = OpenMesh::Utils::HeapT<VertexHandle, HeapInterface>;

  // The first halfedge of smallest priority among the legal ones (the
  // topology test and the binary modules only run for a halfedge that beats
  // the best so far) becomes the vertex's heap entry.
  void heap_vertex(Heap& heap, VertexHandle v) {
    float best = FLT_MAX;
    HalfedgeHandle target;
    // a locked vertex fails is_collapse_legal on every halfedge
    if (!mesh_.status(v).locked()) {
      for (auto h : mesh_.voh_range(v)) {
        const CollapseInfo ci(mesh_, h);
        const float prio = priority_module_->collapse_priority(ci);
        if (!(prio >= 0.0f && prio < best)) continue;
        if (!this->is_collapse_legal(ci) || !binary_legal(ci)) continue;
        best = prio;
        target = h;
      }
    }
    mesh_.property(target_, v) = target;
    if (target.is_valid()) {
      mesh_.property(priority_, v) = best;
      if (heap.is_stored(v))
        heap.update(v);
      else
        heap.insert(v);
    } else {
      if (heap.is_stored(v)) heap.remove(v);
      mesh_.property(priority_, v) = -1;
    }
  }

  bool binary_legal(const CollapseInfo& ci) {
    for (Module* m : binary_modules_)
      if (m->collapse_priority(ci) < 0.0f) return false;
    return true;
  }

  // DecimaterT's loop; go(collapses, vertices, faces) says whether to go on.
  template <class Go>
  std::size_t run(Go go) {
    Heap heap(HeapInterface(mesh_, priority_, heap_position_));
    heap.reserve(mesh_.n_vertices());
    for (auto v : mesh_.vertices()) {
      heap.reset_heap_position(v);
      if (!mesh_.status(v).deleted()) heap_vertex(heap, v);
    }
    std::size_t nv = mesh_.n_vertices(), nf = mesh_.n_faces(), collapses = 0;
    const bool update_normals = mesh_.has_face_normals();
    std::vector<VertexHandle> support;
    while (!heap.empty() && go(collapses, nv, nf)) {
      const VertexHandle vp = heap.front();
      const HalfedgeHandle v0v1 = mesh_.property(target_, vp);
      heap.pop_front();
      CollapseInfo ci(mesh_, v0v1);
      if (!this->is_collapse_legal(ci)) continue;  // checked again, as OpenMesh does
      support.clear();
      for (auto w : mesh_.vv_range(ci.v0)) support.push_back(w);
      ++collapses;
      --nv;
      nf -= mesh_.is_boundary(ci.v0v1) || mesh_.is_boundary(ci.v1v0) ? 1 : 2;
      this->preprocess_collapse(ci);
      mesh_.collapse(v0v1);
      if (update_normals)
        for (auto f : mesh_.vf_range(ci.v1))
          if (!mesh_.status(f).deleted()) mesh_.set_normal(f, mesh_.calc_face_normal(f));
      this->postprocess_collapse(ci);
      for (VertexHandle w : support) heap_vertex(heap, w);
      if (!this->notify_observer(collapses)) return collapses;
    }
    return collapses;
  }

  MeshT& mesh_;
  std::vector<Module*> modules_;
  std::vector<Module*> binary_modules_;
  Module* priority_module_ = nullptr;
  OpenMesh::VPropHandleT<HalfedgeHandle> target_;
  OpenMesh::VPropHandleT<float> priority_;
  OpenMesh::VPropHandleT<int> heap_position_;
};

}  // namespace fairmesh::detail
