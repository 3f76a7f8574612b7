#pragma once
/// @file small_vector.h
/// A vector with inline storage for its first N elements (no heap allocation below N).

#include <array>
#include <cstddef>
#include <vector>

namespace blobtree {

/// Contiguous sequence of trivially copyable T; the first N elements live inside the object,
/// larger sizes move everything to the heap. Value semantics (copy and move).
template <typename T, int N>
class SmallVector {
  public:
    SmallVector() = default;

    std::size_t size() const { return size_; }
    bool empty() const { return size_ == 0; }
    T* data() { return onHeap_ ? heap_.data() : inline_.data(); }
    const T* data() const { return onHeap_ ? heap_.data() : inline_.data(); }
    T& operator[](std::size_t i) { return data()[i]; }
    const T& operator[](std::size_t i) const { return data()[i]; }
    T* begin() { return data(); }
    T* end() { return data() + size_; }
    const T* begin() const { return data(); }
    const T* end() const { return data() + size_; }
    T& back() { return data()[size_ - 1]; }
    const T& back() const { return data()[size_ - 1]; }

    void clear() {
        size_ = 0;
        if (onHeap_) heap_.clear();
    }
    void push_back(const T& v) {
        if (!onHeap_ && size_ < static_cast<std::size_t>(N)) {
            inline_[size_++] = v;
            return;
        }
        if (!onHeap_) {
            heap_.assign(inline_.begin(), inline_.begin() + size_);
            onHeap_ = true;
        }
        heap_.push_back(v);
        ++size_;
    }
    void pop_back() {
        --size_;
        if (onHeap_) heap_.pop_back();
    }
    /// Resizes to @p n elements; new elements are value-initialised.
    void resize(std::size_t n) {
        if (!onHeap_ && n <= static_cast<std::size_t>(N)) {
            for (std::size_t i = size_; i < n; ++i) inline_[i] = T{};
            size_ = n;
            return;
        }
        if (!onHeap_) {
            heap_.assign(inline_.begin(), inline_.begin() + size_);
            onHeap_ = true;
        }
        heap_.resize(n);
        size_ = n;
    }

  private:
    std::array<T, N> inline_{};
    std::vector<T> heap_;
    std::size_t size_ = 0;
    bool onHeap_ = false;
};

}  // namespace blobtree
