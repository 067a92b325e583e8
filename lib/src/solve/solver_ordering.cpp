// Fill-reducing orderings: METIS nested dissection of a system's graph, and the
// same computed on the next coarser level of a refinement hierarchy and lifted
// to the fine unknowns.

#include <metis.h>

#include <algorithm>
#include <array>
#include <numeric>
#include <vector>

#include "solve/solver_internal.hpp"

namespace fairmesh::detail {

namespace {

// METIS_NodeND of the graph given in CSR form (no self loops); new -> old, or
// empty when METIS fails.
std::vector<int> node_nd(std::vector<idx_t>& xadj, std::vector<idx_t>& adjncy) {
  auto n = static_cast<idx_t>(xadj.size() - 1);
  if (n < 2 || adjncy.empty()) return {};
  idx_t options[METIS_NOPTIONS];
  METIS_SetDefaultOptions(options);
  // One refinement pass per uncoarsening level instead of 10: on fandisk's
  // level-3 bi-Laplacian (157500 unknowns, 2.8M off-diagonals) ~19 % less CPU
  // time for 0.6 % more fill (1.4 % more factorization flops).
  options[METIS_OPTION_NITER] = 1;
  std::vector<idx_t> perm(static_cast<std::size_t>(n)), iperm(static_cast<std::size_t>(n));
  if (METIS_NodeND(&n, xadj.data(), adjncy.data(), nullptr, options, perm.data(), iperm.data()) !=
      METIS_OK)
    return {};
  return {perm.begin(), perm.end()};
}

}  // namespace

std::vector<int> metis_ordering(const SymmetricMatrix& M) {
  const auto n = static_cast<std::size_t>(M.rows());
  if (n < 2) return {};
  const int* outer = M.outerIndexPtr();
  const int* inner = M.innerIndexPtr();
  std::vector<idx_t> xadj(n + 1, 0), adjncy;
  adjncy.reserve(static_cast<std::size_t>(M.nonZeros()));
  for (std::size_t j = 0; j < n; ++j) {
    for (int p = outer[j]; p < outer[j + 1]; ++p)
      if (static_cast<std::size_t>(inner[p]) != j) adjncy.push_back(inner[p]);
    xadj[j + 1] = static_cast<idx_t>(adjncy.size());
  }
  return node_nd(xadj, adjncy);
}

namespace {

// Nested dissection of the coarse graph by recursive vertex separators, with
// the fine unknowns assigned to the parts as they go.
class RefinementDissection {
 public:
  RefinementDissection(std::vector<std::size_t> parent_begin, std::vector<int> parents,
                       std::vector<idx_t> xadj, std::vector<idx_t> adjncy)
      : parent_begin_(std::move(parent_begin)),
        parents_(std::move(parents)),
        xadj_(std::move(xadj)),
        adjncy_(std::move(adjncy)),
        extra_(xadj_.size() - 1),
        where_(xadj_.size() - 1, -1),
        local_(xadj_.size() - 1, -1),
        mark_(xadj_.size() - 1, -1) {}

  std::vector<int> run() {
    const std::size_t nc = xadj_.size() - 1, nf = parent_begin_.size() - 1;
    set_.assign(nf, -1);
    std::vector<int> V(nc), F(nf);
    std::iota(V.begin(), V.end(), 0);
    std::iota(F.begin(), F.end(), 0);
    dissect(V, F);
    return std::move(set_);
  }

 private:
  // Parts with at most this many fine unknowns are one constraint set, which
  // CAMD orders by minimum degree. Fandisk's level 3 (157500 unknowns),
  // factorization flops against METIS on the fine system / time of the
  // dissection: 64: +2.6 % / 0.40 s, 256: +3.7 % / 0.24 s, 1024: +7 % / 0.18 s.
  static constexpr std::size_t leaf_unknowns = 256;

  void dissect(const std::vector<int>& V, const std::vector<int>& F) {
    if (F.empty()) return;
    if (F.size() <= leaf_unknowns || V.size() < 3) return leaf(F);
    // V's induced subgraph
    for (std::size_t k = 0; k < V.size(); ++k)
      local_[static_cast<std::size_t>(V[k])] = static_cast<int>(k);
    std::vector<idx_t> xadj(V.size() + 1, 0), adjncy;
    for (std::size_t k = 0; k < V.size(); ++k) {
      const auto c = static_cast<std::size_t>(V[k]);
      auto add = [&](int d) {
        const int l = local_[static_cast<std::size_t>(d)];
        if (l < 0 || mark_[static_cast<std::size_t>(d)] == static_cast<int>(k)) return;
        mark_[static_cast<std::size_t>(d)] = static_cast<int>(k);
        adjncy.push_back(l);
      };
      for (idx_t q = xadj_[c]; q < xadj_[c + 1]; ++q) add(adjncy_[static_cast<std::size_t>(q)]);
      for (int d : extra_[c]) add(d);
      xadj[k + 1] = static_cast<idx_t>(adjncy.size());
    }
    std::vector<idx_t> part(V.size(), 0);
    bool split = false;
    if (!adjncy.empty()) {
      idx_t options[METIS_NOPTIONS];
      METIS_SetDefaultOptions(options);
      idx_t n = static_cast<idx_t>(V.size()), sepsize = 0;
      split = METIS_ComputeVertexSeparator(&n, xadj.data(), adjncy.data(), nullptr, options,
                                           &sepsize, part.data()) == METIS_OK;
    }
    for (int c : V) {
      local_[static_cast<std::size_t>(c)] = -1;
      mark_[static_cast<std::size_t>(c)] = -1;
    }
    std::vector<int> side[3];
    if (split) {
      for (std::size_t k = 0; k < V.size(); ++k) {
        where_[static_cast<std::size_t>(V[k])] = static_cast<int>(part[k]);
        side[part[k]].push_back(V[k]);
      }
      split = !side[0].empty() && !side[1].empty();
    }
    if (!split) {  // disconnected pieces or nothing to cut: one set
      for (int c : V) where_[static_cast<std::size_t>(c)] = -1;
      return leaf(F);
    }
    // A fine unknown between the separator and part 0 goes with part 0, one
    // between the separator and part 1 with the separator: the fine separator
    // is then one fine layer wider than the coarse one on part 1's side only,
    // which is what keeps the two parts' fine unknowns out of each other's
    // 2-ring (the bi-Laplacian's coupling). Part 0 is the side that makes the
    // fine separator smaller.
    std::vector<std::array<bool, 3>> in(F.size(), {false, false, false});
    std::size_t between[2] = {0, 0};  // fine unknowns between the separator and part 0 / 1
    for (std::size_t k = 0; k < F.size(); ++k) {
      const auto f = static_cast<std::size_t>(F[k]);
      for (std::size_t a = parent_begin_[f]; a < parent_begin_[f + 1]; ++a) {
        const int w = where_[static_cast<std::size_t>(parents_[a])];
        if (w >= 0) in[k][static_cast<std::size_t>(w)] = true;
      }
      for (int p = 0; p < 2; ++p)
        if (in[k][static_cast<std::size_t>(p)] && in[k][2] &&
            !in[k][static_cast<std::size_t>(1 - p)])
          ++between[p];
    }
    if (between[0] < between[1]) {
      std::swap(side[0], side[1]);
      for (int c : side[0]) where_[static_cast<std::size_t>(c)] = 0;
      for (int c : side[1]) where_[static_cast<std::size_t>(c)] = 1;
      for (auto& i : in) std::swap(i[0], i[1]);
    }
    std::vector<int> fine[3];
    for (std::size_t k = 0; k < F.size(); ++k) {
      const auto& i = in[k];
      const int to = i[0] && !i[1] ? 0 : i[1] && !i[0] && !i[2] ? 1 : 2;
      fine[to].push_back(F[k]);
    }
    // The fine unknowns between a separator vertex and part 0 stay coupled
    // through that vertex's Laplacian row after the split: its neighbours in
    // part 0 become mutual neighbours there, so that part 0's own separators
    // keep them apart (or together).
    for (int c : side[2]) {
      std::vector<int> ring;
      auto take = [&](int d) {
        if (where_[static_cast<std::size_t>(d)] == 0) ring.push_back(d);
      };
      const auto cs = static_cast<std::size_t>(c);
      for (idx_t q = xadj_[cs]; q < xadj_[cs + 1]; ++q) take(adjncy_[static_cast<std::size_t>(q)]);
      for (int d : extra_[cs]) take(d);
      std::sort(ring.begin(), ring.end());
      ring.erase(std::unique(ring.begin(), ring.end()), ring.end());
      for (int a : ring)
        for (int b : ring)
          if (a != b) extra_[static_cast<std::size_t>(a)].push_back(b);
    }
    for (int c : V) where_[static_cast<std::size_t>(c)] = -1;
    dissect(side[0], fine[0]);
    dissect(side[1], fine[1]);
    leaf(fine[2]);
  }

  void leaf(const std::vector<int>& F) {
    if (F.empty()) return;
    for (int f : F) set_[static_cast<std::size_t>(f)] = next_;
    ++next_;
  }

  std::vector<std::size_t> parent_begin_;
  std::vector<int> parents_;
  std::vector<idx_t> xadj_, adjncy_;
  std::vector<std::vector<int>> extra_;  // edges added by the splits (see dissect)
  std::vector<int> where_, local_, mark_, set_;
  int next_ = 0;
};

}  // namespace

std::vector<int> refinement_constraints(const SparseMatrix& P, const std::vector<int>& free_of,
                                        const RowPattern& rows) {
  const auto nv = static_cast<std::size_t>(P.rows());
  const auto nc = static_cast<std::size_t>(P.cols());
  if (free_of.size() != nv || nc < 2) return {};
  std::size_t nf = 0;
  for (int u : free_of) nf = std::max(nf, static_cast<std::size_t>(u + 1));
  if (nf < 2) return {};
  // Each fine vertex's parents: the coarse vertices of its largest refinement
  // weights (a vertex point: the vertex it moves; an edge point: the edge's two
  // ends; a face point: the face's corners). The coarse graph, pinned vertices
  // included (their Laplacian rows still couple their neighbours): parents of
  // one fine vertex are neighbours (the coarse mesh's edges and its polygons'
  // diagonals).
  std::vector<std::vector<int>> of(nf), adjacent(nc);
  std::vector<int> ps;
  for (std::size_t v = 0; v < nv; ++v) {
    ps.clear();
    double top = 0.0;
    for (SparseMatrix::InnerIterator it(P, static_cast<Eigen::Index>(v)); it; ++it)
      top = std::max(top, std::abs(it.value()));
    if (top > 0.0)
      for (SparseMatrix::InnerIterator it(P, static_cast<Eigen::Index>(v)); it; ++it)
        if (std::abs(it.value()) >= 0.99 * top) ps.push_back(static_cast<int>(it.col()));
    for (int a : ps)
      for (int b : ps)
        if (a != b) adjacent[static_cast<std::size_t>(a)].push_back(b);
    if (free_of[v] >= 0) of[static_cast<std::size_t>(free_of[v])] = ps;
  }
  std::vector<std::size_t> parent_begin(nf + 1, 0);
  std::vector<int> parents;
  parents.reserve(nf * 2);
  for (std::size_t u = 0; u < nf; ++u) {
    parents.insert(parents.end(), of[u].begin(), of[u].end());
    parent_begin[u + 1] = parents.size();
  }
  of.clear();
  for (auto& nb : adjacent) {
    std::sort(nb.begin(), nb.end());
    nb.erase(std::unique(nb.begin(), nb.end()), nb.end());
  }
  // Rows the coarse mesh does not explain (rows over many vertices, e.g. one
  // barycenter row per cage face): a row with two unknowns whose parents
  // neither coincide nor are neighbours makes the parents of all its unknowns
  // mutual neighbours (M couples every pair of a row's unknowns).
  {
    auto neighbours = [&](int a, int b) {
      const auto& nb = adjacent[static_cast<std::size_t>(a)];
      return std::binary_search(nb.begin(), nb.end(), b);
    };
    auto explained = [&](std::size_t u, std::size_t v) {
      for (std::size_t a = parent_begin[u]; a < parent_begin[u + 1]; ++a)
        for (std::size_t b = parent_begin[v]; b < parent_begin[v + 1]; ++b)
          if (parents[a] == parents[b] || neighbours(parents[a], parents[b])) return true;
      return false;
    };
    std::vector<std::vector<int>> added(nc);
    std::vector<int> terms, ps;
    bool any = false;
    for (std::size_t r = 0; r + 1 < rows.outer.size(); ++r) {
      terms.clear();
      for (std::size_t q = rows.outer[r]; q < rows.outer[r + 1]; ++q)
        if (rows.unknown[q] >= 0 && static_cast<std::size_t>(rows.unknown[q]) < nf)
          terms.push_back(rows.unknown[q]);
      bool local = true;
      for (std::size_t i = 0; i < terms.size() && local; ++i)
        for (std::size_t j = i + 1; j < terms.size() && local; ++j)
          local = explained(static_cast<std::size_t>(terms[i]), static_cast<std::size_t>(terms[j]));
      if (local) continue;
      ps.clear();
      for (int t : terms)
        for (std::size_t a = parent_begin[static_cast<std::size_t>(t)];
             a < parent_begin[static_cast<std::size_t>(t) + 1]; ++a)
          ps.push_back(parents[a]);
      std::sort(ps.begin(), ps.end());
      ps.erase(std::unique(ps.begin(), ps.end()), ps.end());
      for (int a : ps)
        for (int b : ps)
          if (a != b) added[static_cast<std::size_t>(a)].push_back(b);
      any = true;
    }
    if (any)
      for (std::size_t c = 0; c < nc; ++c) {
        auto& nb = adjacent[c];
        nb.insert(nb.end(), added[c].begin(), added[c].end());
        std::vector<int>().swap(added[c]);
        std::sort(nb.begin(), nb.end());
        nb.erase(std::unique(nb.begin(), nb.end()), nb.end());
      }
  }
  std::vector<idx_t> xadj(nc + 1, 0), adjncy;
  for (std::size_t c = 0; c < nc; ++c) {
    auto& nb = adjacent[c];
    adjncy.insert(adjncy.end(), nb.begin(), nb.end());
    xadj[c + 1] = static_cast<idx_t>(adjncy.size());
    std::vector<int>().swap(nb);
  }
  return RefinementDissection(std::move(parent_begin), std::move(parents), std::move(xadj),
                              std::move(adjncy))
      .run();
}

}  // namespace fairmesh::detail
