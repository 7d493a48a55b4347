// A run's samples of one quantity, [sample][joint], stored row-major in one contiguous block.
//
// Why not std::vector<std::vector<double>>: the simulator records q, q_d, q̃, u, q̃̇, the memory
// and the disturbance at every metric sample (50 s of the paper case: 8,000 samples), and a vector
// per row was seven heap allocations per sample: on the paper case, malloc and page faults were
// about a tenth of the run. Rows read as `table[s][i]` and iterate as ranges, as before.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace rcgain {

class SampleTable {
 public:
  /// One sample: a view of its `size()` values, valid until the table grows.
  class Row {
   public:
    Row(const double* p, std::size_t n) : p_(p), n_(n) {}
    double operator[](std::size_t i) const { return p_[i]; }
    std::size_t size() const { return n_; }
    const double* begin() const { return p_; }
    const double* end() const { return p_ + n_; }
    const double* data() const { return p_; }
    std::vector<double> vector() const { return {p_, p_ + n_}; }

   private:
    const double* p_;
    std::size_t n_;
  };
  class Iterator {
   public:
    Iterator(const SampleTable* t, std::size_t s) : t_(t), s_(s) {}
    Row operator*() const { return (*t_)[s_]; }
    Iterator& operator++() {
      ++s_;
      return *this;
    }
    bool operator!=(const Iterator& o) const { return s_ != o.s_; }

   private:
    const SampleTable* t_;
    std::size_t s_;
  };

  /// Rows of `columns` values; the first push_back fixes it when it is 0.
  explicit SampleTable(std::size_t columns = 0) : cols_(columns) {}

  std::size_t size() const { return cols_ == 0 ? 0 : data_.size() / cols_; }
  bool empty() const { return data_.empty(); }
  std::size_t columns() const { return cols_; }
  void reserve(std::size_t rows) { data_.reserve(rows * cols_); }
  Row operator[](std::size_t s) const { return {data_.data() + s * cols_, cols_}; }
  Row front() const { return (*this)[0]; }
  Row back() const { return (*this)[size() - 1]; }
  Iterator begin() const { return {this, 0}; }
  Iterator end() const { return {this, size()}; }

  /// Appends the row v[0 .. columns).
  void push_back(const double* v) { data_.insert(data_.end(), v, v + cols_); }
  void push_back(const std::vector<double>& v) {
    if (cols_ == 0 && data_.empty()) cols_ = v.size();
    if (v.size() != cols_)
      throw std::invalid_argument("SampleTable: a row of " + std::to_string(v.size()) + " values in a table of " +
                                  std::to_string(cols_) + " columns");
    push_back(v.data());
  }
  /// Sets the row width of an empty table.
  void set_columns(std::size_t columns) {
    if (data_.empty()) cols_ = columns;
  }
  /// Same width and equal values.
  bool operator==(const SampleTable& o) const { return size() == o.size() && (empty() || cols_ == o.cols_) && data_ == o.data_; }
  bool operator!=(const SampleTable& o) const { return !(*this == o); }
  /// As nested vectors (for the Python module and JSON).
  std::vector<std::vector<double>> nested() const {
    std::vector<std::vector<double>> out;
    out.reserve(size());
    for (std::size_t s = 0; s < size(); ++s) out.push_back((*this)[s].vector());
    return out;
  }

 private:
  std::size_t cols_ = 0;
  std::vector<double> data_;
};

}  // namespace rcgain
