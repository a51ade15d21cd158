#pragma once
// Small HDF5 helpers shared by the DEM and PBM writers: scalar attributes (created or replaced), fixed
// datasets, and series that grow by one row per output so a file is complete up to its last flush.
#include <H5Cpp.h>

#include <string>
#include <vector>

namespace granulate::h5 {

void attr(H5::H5Object& o, const std::string& name, const std::string& value);
void attr(H5::H5Object& o, const std::string& name, double value);
void attr(H5::H5Object& o, const std::string& name, long long value);

/// A scalar string dataset (no size limit, unlike an attribute's 64 KiB): the resolved configuration.
void text(H5::Group& g, const std::string& name, const std::string& value);

/// A double dataset of the given shape (data may be empty when a dimension is 0).
void dataset(H5::Group& g, const std::string& name, const std::vector<double>& data, const std::vector<hsize_t>& dims);

/// Readers: a whole double dataset (flat, row-major) with its shape; a double attribute; a string attribute
/// ("" where it does not exist).
std::vector<double> read_doubles(const H5::Group& g, const std::string& name, std::vector<hsize_t>* dims = nullptr);
double read_attr(const H5::H5Object& o, const std::string& name);
std::string read_text_attr(const H5::H5Object& o, const std::string& name);

/// A double dataset of shape (rows, row_dims...) that grows along its first axis, chunked by row.
class Series {
 public:
  Series() = default;
  Series(H5::Group& g, const std::string& name, std::vector<hsize_t> row_dims);
  /// Opens an existing series (a resumed run).
  static Series open(H5::Group& g, const std::string& name);
  /// Keeps the first `rows` rows.
  void truncate(hsize_t rows);
  /// Appends one row of prod(row_dims) values.
  void append(const double* row);
  void append(const std::vector<double>& row) { append(row.data()); }
  hsize_t rows() const { return rows_; }

 private:
  H5::DataSet ds_;
  std::vector<hsize_t> dims_;  // current shape, first axis = rows
  hsize_t rows_ = 0;
};

}  // namespace granulate::h5
