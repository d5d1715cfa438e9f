#include "formats/image/image.h"

#include <stdexcept>

namespace mg {

int Image::FindChannelIndex(const std::string &name) const {
    for (size_t i = 0; i < channelNames.size(); ++i)
        if (channelNames[i] == name) return int(i);
    return -1;
}

const std::vector<float> *Image::FindChannel(const std::string &name) const {
    int i = FindChannelIndex(name);
    return i < 0 ? nullptr : &channels[size_t(i)];
}

std::vector<float> *Image::FindChannel(const std::string &name) {
    int i = FindChannelIndex(name);
    return i < 0 ? nullptr : &channels[size_t(i)];
}

std::vector<float> &Image::AddChannel(const std::string &name, float fill) {
    if (name.empty()) throw std::invalid_argument("empty channel name");
    if (FindChannelIndex(name) >= 0) throw std::invalid_argument("duplicate channel " + name);
    channelNames.push_back(name);
    channels.emplace_back(PixelCount(), fill);
    return channels.back();
}

void Image::SetAttribute(const std::string &name, const std::string &value) {
    for (auto &a : stringAttributes)
        if (a.first == name) {
            a.second = value;
            return;
        }
    stringAttributes.emplace_back(name, value);
}

const std::string *Image::FindAttribute(const std::string &name) const {
    for (const auto &a : stringAttributes)
        if (a.first == name) return &a.second;
    return nullptr;
}

}  // namespace mg
