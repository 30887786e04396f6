// The package's promises about itself: every dependency key in package.xml is provided by a line
// of scripts/debian-packages.txt (the one list scripts/setup installs).
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>

namespace {

std::string readFile(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << "cannot read " << path;
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::set<std::string> packageXmlKeys() {
  const std::string xml = readFile(std::string(POM_SOURCE_DIR) + "/package.xml");
  const std::regex dep("<(depend|build_depend|exec_depend|test_depend|buildtool_depend)>([^<]+)</");
  std::set<std::string> keys;
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), dep); it != std::sregex_iterator();
       ++it) {
    keys.insert((*it)[2]);
  }
  return keys;
}

std::set<std::string> providedKeys() {
  std::istringstream in(readFile(std::string(POM_SOURCE_DIR) + "/scripts/debian-packages.txt"));
  std::set<std::string> keys;
  std::string line;
  while (std::getline(in, line)) {
    line = line.substr(0, line.find('#'));
    std::istringstream fields(line);
    std::string debian, key;
    if (fields >> debian >> key) keys.insert(key);
  }
  return keys;
}

}  // namespace

TEST(Packaging, PackageXmlDeclaresTheCoreDependencies) {
  const auto keys = packageXmlKeys();
  for (const char* k :
       {"catkin", "roscpp", "eigen", "assimp", "dcmtk", "yaml-cpp", "rostest", "gtest"}) {
    EXPECT_TRUE(keys.count(k)) << "package.xml does not declare " << k;
  }
}

TEST(Packaging, EveryPackageXmlKeyIsInstalledBySetup) {
  const auto provided = providedKeys();
  ASSERT_FALSE(provided.empty());
  for (const auto& key : packageXmlKeys()) {
    EXPECT_TRUE(provided.count(key))
        << "package.xml key '" << key << "' has no line in scripts/debian-packages.txt";
  }
}
