#include "granulate/h5.hpp"
#include <algorithm>

namespace granulate::h5 {

namespace {
H5::Attribute fresh(H5::H5Object& o, const std::string& name, const H5::DataType& t) {
  if (o.attrExists(name)) o.removeAttr(name);
  return o.createAttribute(name, t, H5::DataSpace(H5S_SCALAR));
}
}  // namespace

void attr(H5::H5Object& o, const std::string& name, const std::string& value) {
  H5::StrType st(H5::PredType::C_S1, value.size() + 1);
  fresh(o, name, st).write(st, value.c_str());
}
void attr(H5::H5Object& o, const std::string& name, double value) {
  fresh(o, name, H5::PredType::NATIVE_DOUBLE).write(H5::PredType::NATIVE_DOUBLE, &value);
}
void attr(H5::H5Object& o, const std::string& name, long long value) {
  fresh(o, name, H5::PredType::NATIVE_LLONG).write(H5::PredType::NATIVE_LLONG, &value);
}

void text(H5::Group& g, const std::string& name, const std::string& value) {
  H5::StrType st(H5::PredType::C_S1, value.size() + 1);
  g.createDataSet(name, st, H5::DataSpace(H5S_SCALAR)).write(value.c_str(), st);
}

void dataset(H5::Group& g, const std::string& name, const std::vector<double>& data, const std::vector<hsize_t>& dims) {
  H5::DataSpace sp(int(dims.size()), dims.data());
  H5::DataSet ds = g.createDataSet(name, H5::PredType::NATIVE_DOUBLE, sp);
  if (!data.empty()) ds.write(data.data(), H5::PredType::NATIVE_DOUBLE);
}

std::vector<double> read_doubles(const H5::Group& g, const std::string& name, std::vector<hsize_t>* dims) {
  H5::DataSet d = g.openDataSet(name);
  H5::DataSpace sp = d.getSpace();
  if (dims) {
    dims->assign(std::size_t(sp.getSimpleExtentNdims()), 0);
    if (!dims->empty()) sp.getSimpleExtentDims(dims->data());
  }
  std::vector<double> v(std::size_t(sp.getSimpleExtentNpoints()));
  if (!v.empty()) d.read(v.data(), H5::PredType::NATIVE_DOUBLE);
  return v;
}

double read_attr(const H5::H5Object& o, const std::string& name) {
  double v = 0;
  o.openAttribute(name).read(H5::PredType::NATIVE_DOUBLE, &v);
  return v;
}

std::string read_text_attr(const H5::H5Object& o, const std::string& name) {
  if (!o.attrExists(name)) return "";
  H5::Attribute a = o.openAttribute(name);
  std::string s;
  a.read(a.getStrType(), s);
  return s;
}

Series::Series(H5::Group& g, const std::string& name, std::vector<hsize_t> row_dims) {
  dims_.push_back(0);
  dims_.insert(dims_.end(), row_dims.begin(), row_dims.end());
  std::vector<hsize_t> maxd = dims_, chunk = dims_;
  maxd[0] = H5S_UNLIMITED;
  // Chunks of about 64 KiB, at least one row: small rows are batched, large ones stay one row per chunk.
  hsize_t row = 1;
  for (std::size_t k = 1; k < dims_.size(); ++k) row *= std::max<hsize_t>(dims_[k], 1);
  chunk[0] = std::max<hsize_t>(1, 8192 / row);
  for (std::size_t k = 1; k < chunk.size(); ++k) chunk[k] = std::max<hsize_t>(chunk[k], 1);
  H5::DSetCreatPropList pl;
  pl.setChunk(int(chunk.size()), chunk.data());
  ds_ = g.createDataSet(name, H5::PredType::NATIVE_DOUBLE, H5::DataSpace(int(dims_.size()), dims_.data(), maxd.data()), pl);
}

Series Series::open(H5::Group& g, const std::string& name) {
  Series s;
  s.ds_ = g.openDataSet(name);
  H5::DataSpace sp = s.ds_.getSpace();
  s.dims_.resize(std::size_t(sp.getSimpleExtentNdims()));
  sp.getSimpleExtentDims(s.dims_.data());
  s.rows_ = s.dims_[0];
  return s;
}

void Series::truncate(hsize_t rows) {
  if (rows >= rows_) return;
  dims_[0] = rows_ = rows;
  ds_.extend(dims_.data());
}

void Series::append(const double* row) {
  std::vector<hsize_t> start(dims_.size(), 0), count = dims_;
  start[0] = rows_;
  count[0] = 1;
  dims_[0] = ++rows_;
  ds_.extend(dims_.data());
  H5::DataSpace file = ds_.getSpace();
  file.selectHyperslab(H5S_SELECT_SET, count.data(), start.data());
  H5::DataSpace mem(int(count.size()), count.data());
  ds_.write(row, H5::PredType::NATIVE_DOUBLE, mem, file);
}

}  // namespace granulate::h5
