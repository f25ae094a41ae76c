#pragma once

#include <Eigen/Dense>
#include <vector>

namespace amb::plant {

// y = A z for a sparse A whose nonzeros fall into independent blocks: assign() finds the connected
// components of A's rows and columns (a row joins every column it uses) and keeps each as a small
// dense product. The transition step's [Phi Gamma] is of this kind (the four current loops, the
// rotor with its filters, the constant columns), so a step costs the block entries, not n x nz.
class BlockProduct {
 public:
  void assign(const Eigen::MatrixXd& a);
  // Writes the rows of y that A has (y must be at least A's row count long).
  void apply(const Eigen::VectorXd& z, Eigen::VectorXd& y) const;
  int blocks() const { return static_cast<int>(blocks_.size()); }
  long entries() const;  // multiplications a product takes

 private:
  struct Block {
    std::vector<int> rows, cols;
    Eigen::MatrixXd a;
    mutable Eigen::VectorXd in, out;
  };
  std::vector<Block> blocks_;
};

}  // namespace amb::plant
