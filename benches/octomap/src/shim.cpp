// A C interface to the few OctoMap calls the benchmark needs: a tree with
// OctoMap's default sensor model set explicitly, insertPointCloud of a fan of
// points at z = 0, the sizes of computeUpdate's key sets, memory use.
#include <octomap/octomap.h>
#include <cstddef>

using octomap::KeySet;
using octomap::OcTree;
using octomap::point3d;
using octomap::Pointcloud;

static Pointcloud cloud(const float* xy, size_t n) {
    Pointcloud pc;
    pc.reserve(n);
    for (size_t i = 0; i < n; ++i) pc.push_back(xy[2 * i], xy[2 * i + 1], 0.0f);
    return pc;
}

extern "C" {

void* om_new(double resolution) {
    OcTree* t = new OcTree(resolution);
    t->setProbHit(0.7);
    t->setProbMiss(0.4);
    t->setClampingThresMin(0.12);
    t->setClampingThresMax(0.97);
    return t;
}

void om_free(void* t) { delete static_cast<OcTree*>(t); }

// One reading: the fan's end points `xy` (n pairs), the sensor at (ox, oy),
// rays truncated at `maxrange` (no hit beyond it).
void om_insert(void* t, const float* xy, size_t n, float ox, float oy, double maxrange, int lazy) {
    OcTree* tree = static_cast<OcTree*>(t);
    tree->insertPointCloud(cloud(xy, n), point3d(ox, oy, 0.0f), maxrange, lazy != 0, false);
}

// Voxels one such reading updates: |free \ occupied| + |occupied|.
size_t om_touched(void* t, const float* xy, size_t n, float ox, float oy, double maxrange) {
    OcTree* tree = static_cast<OcTree*>(t);
    KeySet free_cells, occupied_cells;
    tree->computeUpdate(cloud(xy, n), point3d(ox, oy, 0.0f), free_cells, occupied_cells, maxrange);
    return free_cells.size() + occupied_cells.size();
}

size_t om_memory(void* t) { return static_cast<OcTree*>(t)->memoryUsage(); }

size_t om_leafs(void* t) { return static_cast<OcTree*>(t)->getNumLeafNodes(); }
}
