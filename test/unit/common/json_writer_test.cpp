#include "particle_organ_model/core/common/json_writer.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace particle_organ_model::core;

namespace {

TEST(JsonWriter, CompactObject) {
  JsonWriter w;
  w.beginObject().field("vertices", 12).field("closed", true).field("name", "liver \"L\"\n");
  w.key("bbox").value(Vec3(0.5, -1, 2)).field("none", std::nan("")).key("list").beginArray();
  w.value(1).value(2.5).endArray().key("empty").beginObject().endObject();
  w.endObject();
  EXPECT_EQ(w.str(),
            "{\"vertices\":12,\"closed\":true,\"name\":\"liver \\\"L\\\"\\n\",\"bbox\":[0.5,-1,2],"
            "\"none\":null,\"list\":[1,2.5],\"empty\":{}}");
}

TEST(JsonWriter, DoublesRoundTrip) {
  JsonWriter w;
  w.value(0.1);
  EXPECT_EQ(std::stod(w.str()), 0.1);
  JsonWriter inf;
  inf.value(INFINITY);
  EXPECT_EQ(inf.str(), "null");
}

TEST(JsonWriter, ControlCharactersAreEscaped) {
  EXPECT_EQ(JsonWriter::quoted(std::string("a\x01"
                                           "b\\")),
            "\"a\\u0001b\\\\\"");
}

TEST(JsonWriter, Pretty) {
  JsonWriter w(2);
  w.beginObject().field("a", 1).key("b").beginArray().value("x").endArray().endObject();
  EXPECT_EQ(w.str(), "{\n  \"a\": 1,\n  \"b\": [\n    \"x\"\n  ]\n}");
}

TEST(JsonWriter, MisuseThrows) {
  JsonWriter w;
  w.beginObject();
  EXPECT_THROW(w.value(1), InvalidArgument);
  EXPECT_THROW(w.endArray(), InvalidArgument);
  EXPECT_THROW(w.str(), InvalidArgument);
  JsonWriter a;
  a.beginArray();
  EXPECT_THROW(a.key("k"), InvalidArgument);
  JsonWriter two;
  two.value(1);
  EXPECT_THROW(two.value(2), InvalidArgument);
}

}  // namespace
