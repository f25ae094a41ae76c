#include "plant/block_product.h"

namespace amb::plant {

void BlockProduct::assign(const Eigen::MatrixXd& a) {
  // Union-find over rows and columns (column c is node rows + c): a row joins every column it uses.
  const int rows = static_cast<int>(a.rows()), cols = static_cast<int>(a.cols());
  std::vector<int> parent(static_cast<size_t>(rows + cols));
  for (size_t k = 0; k < parent.size(); ++k) parent[k] = static_cast<int>(k);
  auto find = [&](int k) {
    while (parent[static_cast<size_t>(k)] != k) k = parent[static_cast<size_t>(k)] = parent[static_cast<size_t>(parent[static_cast<size_t>(k)])];
    return k;
  };
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      if (a(r, c) != 0.0) parent[static_cast<size_t>(find(r))] = find(rows + c);
  blocks_.clear();
  std::vector<int> block_of(static_cast<size_t>(rows + cols), -1);
  for (int r = 0; r < rows; ++r) {
    const int root = find(r);
    if (block_of[static_cast<size_t>(root)] < 0) {
      block_of[static_cast<size_t>(root)] = static_cast<int>(blocks_.size());
      blocks_.emplace_back();
    }
    blocks_[static_cast<size_t>(block_of[static_cast<size_t>(root)])].rows.push_back(r);
  }
  for (int c = 0; c < cols; ++c) {
    const int b = block_of[static_cast<size_t>(find(rows + c))];
    if (b >= 0) blocks_[static_cast<size_t>(b)].cols.push_back(c);  // else a column no row uses
  }
  for (Block& b : blocks_) {
    b.a.resize(static_cast<Eigen::Index>(b.rows.size()), static_cast<Eigen::Index>(b.cols.size()));
    for (size_t i = 0; i < b.rows.size(); ++i)
      for (size_t j = 0; j < b.cols.size(); ++j)
        b.a(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = a(b.rows[i], b.cols[j]);
    b.in = Eigen::VectorXd::Zero(b.a.cols());
    b.out = Eigen::VectorXd::Zero(b.a.rows());
  }
}

void BlockProduct::apply(const Eigen::VectorXd& z, Eigen::VectorXd& y) const {
  for (const Block& b : blocks_) {
    for (size_t j = 0; j < b.cols.size(); ++j) b.in(static_cast<Eigen::Index>(j)) = z(b.cols[j]);
    if (b.cols.empty()) {
      b.out.setZero();
    } else {
      b.out.noalias() = b.a * b.in;
    }
    for (size_t i = 0; i < b.rows.size(); ++i) y(b.rows[i]) = b.out(static_cast<Eigen::Index>(i));
  }
}

long BlockProduct::entries() const {
  long n = 0;
  for (const Block& b : blocks_) n += static_cast<long>(b.a.size());
  return n;
}

}  // namespace amb::plant
