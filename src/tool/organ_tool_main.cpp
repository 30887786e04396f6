#include <iostream>
#include <string>

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help") {
    std::cout << "organ_tool: particle organ model command line\n";
    return 0;
  }
  return 1;
}
