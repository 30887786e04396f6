// The shape spec syntax: every documented example parses to the right shape; bad specs are refused
// with InvalidArgument naming the key or value.
#include "particle_organ_model/core/shapes/implicit_spec.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "particle_organ_model/core/common/errors.hpp"

namespace pom = particle_organ_model;
using namespace pom::core;

namespace {

// The message of the InvalidArgument thrown by parseShape(spec), or "" if none.
std::string errorOf(const std::string& spec) {
  try {
    parseShape(spec);
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(ImplicitSpec, PrimitivesParseWithTheirParameters) {
  const auto s = parseShape("sphere:r=0.05");
  EXPECT_EQ(s->typeName(), "sphere");
  EXPECT_NEAR(s->signedDistance(Vec3(0.1, 0, 0)), 0.05, 1e-15);

  const auto e = parseShape(" ellipsoid : a=0.1, b=0.07, c=0.05 ");
  EXPECT_EQ(e->parameters(), (std::map<std::string, double>{{"a", 0.1}, {"b", 0.07}, {"c", 0.05}}));
  const auto t = parseShape("torus:R=0.06,r=0.02");
  EXPECT_NEAR(t->signedDistance(Vec3(0.06, 0, 0)), -0.02, 1e-15);
  const auto b = parseShape("box:x=0.1,y=0.05,z=0.04,round=0.01");
  EXPECT_NEAR(b->signedDistance(Vec3(0.05, 0, 0)), 0.0, 1e-15);
  EXPECT_NEAR(b->parameters().at("round"), 0.01, 0);
  EXPECT_NEAR(parseShape("box:x=0.1,y=0.05,z=0.04")->parameters().at("round"), 0.0, 0);
  const auto c = parseShape("capsule:r=0.02,length=0.1");
  EXPECT_NEAR(c->signedDistance(Vec3(0, 0, 0.07)), 0.0, 1e-15);
  const auto q = parseShape("superquadric:a=0.1,b=0.08,c=0.06,e1=0.5,e2=1.5");
  EXPECT_EQ(q->typeName(), "superquadric");
  EXPECT_NEAR(q->signedDistance(Vec3(0, 0, 0.06)), 0.0, 1e-12);
}

TEST(ImplicitSpec, PoseKeys) {
  const auto s = parseShape("sphere:r=0.05,center=0.01;-0.02;1e-1");
  EXPECT_NEAR(s->signedDistance(Vec3(0.01, -0.02, 0.1)), -0.05, 1e-15);
  // A capsule along z rotated by 90 degrees about y lies along x.
  const auto c = parseShape("capsule:r=0.01,length=0.1,axis=0;2;0,angle_deg=90");
  EXPECT_NEAR(c->signedDistance(Vec3(0.06, 0, 0)), 0.0, 1e-12);
  EXPECT_NEAR(c->signedDistance(Vec3(0, 0, 0.06)), 0.05, 1e-12);
}

TEST(ImplicitSpec, CsgNests) {
  const auto d = parseShape("difference(box:x=0.1,y=0.1,z=0.1 | sphere:r=0.03)");
  EXPECT_EQ(d->typeName(), "difference");
  EXPECT_FALSE(d->inside(Vec3::Zero()));
  EXPECT_TRUE(d->inside(Vec3(0.04, 0.04, 0.04)));
  const auto u = parseShape(
      "union(sphere:r=0.03,center=-0.02;0;0 | sphere:r=0.03,center=0.02;0;0 |"
      " intersection(box:x=0.02,y=0.02,z=0.2 | sphere:r=0.09)):center=0;0;0.05");
  EXPECT_EQ(u->typeName(), "union");
  EXPECT_TRUE(u->inside(Vec3(0.045, 0, 0.05)));
  EXPECT_TRUE(u->inside(Vec3(0, 0, 0.05 + 0.085)));
  EXPECT_FALSE(u->inside(Vec3(0, 0, 0.05 + 0.095)));
  const ShapeSpec tree = parseShapeSpec("union(sphere:r=1|sphere:r=2)");
  ASSERT_EQ(tree.children.size(), 2u);
  EXPECT_EQ(tree.children[1].params.at("r"), 2.0);
}

TEST(ImplicitSpec, YamlFriendlyBuilder) {
  const auto s = makeShape("ellipsoid", {{"a", 0.1}, {"b", 0.07}, {"c", 0.05}}, Vec3(0, 0, 0.2),
                           rotationFromAxisAngle(Vec3::UnitZ(), 90));
  EXPECT_NEAR(s->signedDistance(Vec3(0, 0.1, 0.2)), 0.0, 1e-12);  // a now along y
  const auto u = makeCsg("union", {s, makeShape("sphere", {{"r", 0.01}})});
  EXPECT_TRUE(u->inside(Vec3::Zero()));
  EXPECT_THROW(makeCsg("xor", {s, s}), InvalidArgument);
  ShapeSpec spec;
  spec.type = "intersection";
  spec.children.resize(2);
  spec.children[0].type = "sphere";
  spec.children[0].params["r"] = 0.05;
  spec.children[1].type = "box";
  spec.children[1].params = {{"x", 0.05}, {"y", 0.05}, {"z", 0.05}};
  EXPECT_NEAR(buildShape(spec)->signedDistance(Vec3(0.1, 0, 0)), 0.075, 1e-15);
}

TEST(ImplicitSpec, ErrorsNameTheDefect) {
  auto has = [](const std::string& msg, const std::string& what) {
    return msg.find(what) != std::string::npos;
  };
  EXPECT_TRUE(has(errorOf("cube:r=1"), "unknown shape type 'cube'"));
  EXPECT_TRUE(has(errorOf("ellipsoid:a=0.1,b=0.1"), "missing parameter 'c'"));
  EXPECT_TRUE(has(errorOf("sphere:r=-0.05"), "'r' must be > 0"));
  EXPECT_TRUE(has(errorOf("sphere:r=nan"), "not finite"));
  EXPECT_TRUE(has(errorOf("sphere:r=inf"), "not finite"));
  EXPECT_TRUE(has(errorOf("sphere:r=0.05x"), "'0.05x' of 'r' is not a number"));
  EXPECT_TRUE(has(errorOf("sphere:radius=0.05"), "unknown parameter 'radius'"));
  EXPECT_TRUE(has(errorOf("sphere:r=0.05,r=0.06"), "'r' given twice"));
  EXPECT_TRUE(has(errorOf("sphere:r="), "missing value for 'r'"));
  EXPECT_TRUE(has(errorOf("sphere:r=0.1,center=1;2"), "'center' needs 3 values"));
  EXPECT_TRUE(has(errorOf("sphere:r=0.1,axis=0;0;1"), "'axis' and 'angle_deg'"));
  EXPECT_TRUE(has(errorOf("sphere:r=0.1,axis=0;0;0,angle_deg=3"), "non-zero"));
  EXPECT_TRUE(has(errorOf("torus:R=0.02,r=0.03"), "must be < major radius"));
  EXPECT_TRUE(has(errorOf("box:x=0.1,y=0.1,z=0.1,round=0.2"), "'round'"));
  EXPECT_TRUE(has(errorOf("union(sphere:r=1)"), "at least 2"));
  EXPECT_TRUE(has(errorOf("union(sphere:r=1|sphere:r=2"), "expected ')'"));
  EXPECT_TRUE(has(errorOf("union(sphere:r=1|sphere:r=2):r=3"), "not a pose key"));
  EXPECT_TRUE(has(errorOf("sphere:r=1)"), "unexpected ')'"));
  EXPECT_TRUE(has(errorOf("sphere"), "expected ':'"));
  EXPECT_TRUE(has(errorOf(""), "empty"));
  EXPECT_TRUE(has(errorOf("superquadric:a=1,b=1,c=1,e1=1,e2=5"), "'e2'"));
  EXPECT_THROW(makeShape("sphere", {{"r", std::nan("")}}), InvalidArgument);
  EXPECT_THROW(makeShape("sphere", {}), InvalidArgument);
  EXPECT_THROW(makeShape("sphere", {{"r", 1}}, Vec3(std::nan(""), 0, 0)), InvalidArgument);
}
