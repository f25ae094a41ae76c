// fmu_describe_<unit> RESOURCES OUT.xml: writes the modelDescription.xml of the FMU whose unit this
// executable links (controller_unit.cpp or plant_unit.cpp), from the unit's own variable table and
// the model files in RESOURCES/model (the scalings in the descriptions). The CMake target `fmu`
// runs it while packing the FMU (host/fmi/CMakeLists.txt).
#include <cstdio>
#include <exception>
#include <fstream>

#include "fmi/unit.h"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s RESOURCES_DIR OUT.xml\n", argv[0]);
    return 2;
  }
  try {
    const std::string xml = amb::fmi::model_description(*amb::fmi::make_unit(argv[1]), amb::fmi::unit_info());
    std::ofstream out(argv[2], std::ios::binary);
    out << xml;
    out.close();
    if (!out) {
      std::fprintf(stderr, "%s: cannot write the model description (check the folder)\n", argv[2]);
      return 1;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
