// SPDX-License-Identifier: Apache-2.0
/// @file WeightSource concept and the binder that layers use to fetch weights by PyTorch name.
#pragma once

#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <spvloc/core/error.hpp>
#include <spvloc/tensor/weight_view.hpp>

namespace spvloc::nn {

/// Anything that finds a float32 tensor by its PyTorch state_dict key (io::SafeTensors, a map in
/// a test). `find` returns nullopt for an unknown name; the network never parses files itself.
template <class S>
concept WeightSource = requires(const S& s, std::string_view name) {
    { s.find(name) } -> std::convertible_to<std::optional<tensor::WeightView>>;
};

/// A weight source that knows the file it was read from (io::SafeTensors does).
template <class S>
concept HasPath = requires(const S& s) {
    { s.path() } -> std::convertible_to<std::string>;
};

/// How error messages name a weight source: "weights 'FILE'" when it has a path, else "weights".
template <WeightSource S> [[nodiscard]] std::string describe_source(const S& source) {
    if constexpr (HasPath<S>)
        return "weights '" + std::string(source.path()) + "'";
    else
        return "weights";
}

/// How a query photo becomes network input, a property of the weights (metadata
/// `query_normalization`, absent = imagenet): `imagenet` is the reference's fixed ImageNet mean
/// and standard deviation; `per_image` shifts and scales each channel to zero mean and unit
/// standard deviation over the photo, so that exposure, contrast and white balance do not
/// change the input (beyond the reference: docs/training.md, "query normalisation").
enum class QueryNormalization { imagenet, per_image };

/// The normalisation a weight file's `query_normalization` metadata names (absent: imagenet).
/// Throws config_error naming `source` for any other value.
[[nodiscard]] inline QueryNormalization
query_normalization_of(const std::optional<std::string>& value, const std::string& source) {
    if (!value || *value == "imagenet")
        return QueryNormalization::imagenet;
    if (*value == "per_image")
        return QueryNormalization::per_image;
    throw config_error(source + ": metadata 'query_normalization' is '" + *value +
                       "', expected 'imagenet' or 'per_image'");
}

/// Type-erased WeightSource plus a name prefix, so that layers bind without being templates.
class Weights {
  public:
    template <WeightSource S>
    explicit Weights(const S& source)
        : find_([&source](std::string_view n) -> std::optional<tensor::WeightView> {
              return source.find(n);
          }),
          source_name_(describe_source(source)) {}

    /// The same source with `prefix` + "." appended to the current prefix.
    [[nodiscard]] Weights operator[](std::string_view prefix) const {
        Weights w = *this;
        w.prefix_ = prefix_ + std::string(prefix) + ".";
        return w;
    }
    [[nodiscard]] Weights operator[](int index) const { return (*this)[std::to_string(index)]; }

    /// Full key of `name` under the current prefix.
    [[nodiscard]] std::string key(std::string_view name) const {
        return prefix_ + std::string(name);
    }

    /// Copy of the tensor `name`; throws config_error if it is missing or holds a NaN or an
    /// infinity (such weights give NaN poses with exit 0), shape_error if its shape differs from
    /// `shape` (the messages name the file, the key and the shapes or the first bad index).
    [[nodiscard]] std::vector<float> load(std::string_view name,
                                          std::vector<std::int64_t> shape) const {
        const std::string k = key(name);
        const auto found = find_(k);
        if (!found)
            throw config_error(source_name_ + ": missing tensor '" + k + "' (expected shape " +
                               tensor::shape_string(shape) + ")");
        if (!std::equal(found->shape.begin(), found->shape.end(), shape.begin(), shape.end()))
            throw shape_error(source_name_ + ": tensor '" + k + "' has shape " +
                              tensor::shape_string(found->shape) + ", expected " +
                              tensor::shape_string(shape));
        std::vector<float> values(found->data.begin(), found->data.end());
        for (std::size_t i = 0; i < values.size(); ++i)
            if (!std::isfinite(values[i]))
                throw config_error(source_name_ + ": tensor '" + k + "' holds " +
                                   (std::isnan(values[i]) ? "NaN" : "an infinity") +
                                   " at flat index " + std::to_string(i));
        return values;
    }

  private:
    std::function<std::optional<tensor::WeightView>(std::string_view)> find_;
    std::string source_name_;
    std::string prefix_;
};

} // namespace spvloc::nn
