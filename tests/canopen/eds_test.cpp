// The EDS reader (drivers/canopen/include/gantry/canopen/eds.hpp) on small hand-written files: what
// a good file gives, and the line, section, key and reason of every kind of broken one.
#include "gantry/canopen/eds.hpp"

#include <gtest/gtest.h>

#include <string>

namespace gantry::canopen::eds {
namespace {

// The smallest file CiA 306 allows, plus one RECORD and a manufacturer object.
const std::string kGood = R"(; a comment
[FileInfo]
FileName=tiny.eds

[MandatoryObjects]
SupportedObjects=3
1=0x1000
2=0x1001
3=0x1018

[OptionalObjects]
SupportedObjects=1
1=0x1017

[ManufacturerObjects]
SupportedObjects=1
1=0x2000

[1000]
ParameterName=Device type
ObjectType=0x7
DataType=0x0007
AccessType=const
DefaultValue=0x00020192
PDOMapping=0

[1001]
ParameterName=Error register
DataType=0x0005
AccessType=ro
PDOMapping=1

[1017]
ParameterName=Producer heartbeat time
DataType=0x0006
AccessType=rw
DefaultValue=100 ; ms, an inline comment after whitespace
LowLimit=0
HighLimit=0xFFFF

[1018]
ParameterName=Identity object
ObjectType=0x9
SubNumber=2

[1018sub0]
ParameterName=Highest sub-index
DataType=0x0005
AccessType=const
DefaultValue=1

[1018sub1]
ParameterName=Vendor;ID
DataType=0x0007
AccessType=ro
DefaultValue=$NODEID+0x180

[2000]
parametername=Vendor thing
datatype=0x0003
accesstype=RW
defaultvalue=-5
)";

// kGood with `from` (first occurrence) replaced by `to`.
std::string edited(const std::string& from, const std::string& to) {
  std::string s = kGood;
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

EdsError refused(const std::string& text) {
  const ParseResult r = parse(text, "x.eds");
  EXPECT_FALSE(r.ok());
  return r.error.value_or(EdsError{});
}

TEST(EdsReader, ReadsObjectsAndSubObjects) {
  const ParseResult r = parse(kGood, "tiny.eds");
  ASSERT_TRUE(r.ok()) << r.error->message();
  const Eds& e = r.eds;
  ASSERT_EQ(e.objects.size(), 7u);
  const Object* dt = e.find(0x1000, 0);
  ASSERT_NE(dt, nullptr);
  EXPECT_EQ(dt->parameter_name, "Device type");
  EXPECT_EQ(dt->data_type, 0x0007);
  EXPECT_EQ(data_type_size(dt->data_type), 4);
  EXPECT_EQ(dt->access, Access::kConst);
  EXPECT_EQ(dt->default_value->value, 0x00020192);
  EXPECT_FALSE(dt->pdo_mapping);
  EXPECT_TRUE(e.find(0x1001, 0)->pdo_mapping);
  const Object* hb = e.find(0x1017, 0);
  EXPECT_EQ(hb->default_value->value, 100);  // the inline comment is gone
  EXPECT_EQ(hb->high_limit->value, 0xFFFF);
  const Object* id = e.find_object(0x1018);
  EXPECT_EQ(id->object_type, ObjectType::kRecord);
  EXPECT_EQ(id->sub_number, 2);
  const Object* vendor = e.find(0x1018, 1);
  ASSERT_NE(vendor, nullptr);
  EXPECT_TRUE(vendor->is_sub);
  EXPECT_EQ(vendor->parameter_name, "Vendor;ID");  // no whitespace before ';': not a comment
  EXPECT_TRUE(vendor->default_value->plus_node_id);
  EXPECT_EQ(vendor->default_value->value, 0x180);
  EXPECT_EQ(e.find(0x1018, 2), nullptr);
  EXPECT_EQ(e.find(0x1017, 1), nullptr);  // a VAR has sub 0 only
  // Keys in any case; a negative default of a signed type.
  const Object* m = e.find(0x2000, 0);
  EXPECT_EQ(m->access, Access::kRw);
  EXPECT_EQ(m->default_value->value, -5);
  EXPECT_EQ(m->line, 58);
}

TEST(EdsReader, MissingMandatoryListSection) {
  std::string s = kGood;
  s.replace(s.find("[MandatoryObjects]"), 18, "[Mandatory]");
  const EdsError e = refused(s);
  EXPECT_EQ(e.section, "MandatoryObjects");
  EXPECT_EQ(e.message(), "x.eds: [MandatoryObjects] missing section (CiA 306 requires it)");
}

TEST(EdsReader, ListedObjectWithoutItsSection) {
  const EdsError e = refused(edited("1=0x1017", "1=0x1016"));
  EXPECT_EQ(e.message(),
            "x.eds:13: [OptionalObjects] 1: 0x1016 is listed, but has no section [1016]");
}

TEST(EdsReader, ObjectInNoList) {
  const EdsError e = refused(edited("SupportedObjects=1\n1=0x1017\n", "SupportedObjects=0\n"));
  EXPECT_EQ(e.section, "1017");
  EXPECT_NE(e.reason.find("in none of [MandatoryObjects]"), std::string::npos) << e.message();
}

TEST(EdsReader, CountOfTheListMustMatch) {
  const EdsError e = refused(edited("SupportedObjects=3", "SupportedObjects=4"));
  EXPECT_EQ(e.message(),
            "x.eds:6: [MandatoryObjects] SupportedObjects: says 4, the section lists 3");
}

TEST(EdsReader, ManufacturerObjectInTheWrongList) {
  const EdsError e = refused(edited("1=0x1017", "1=0x2000"));
  EXPECT_EQ(e.line, 13);
  EXPECT_NE(e.reason.find("is a manufacturer object"), std::string::npos) << e.message();
}

TEST(EdsReader, BadNumbers) {
  EXPECT_EQ(refused(edited("DefaultValue=100 ;", "DefaultValue=10O ;")).message(),
            "x.eds:37: [1017] DefaultValue: \"10O\" is not a number (decimal, 0x hex, 0 octal, "
            "$NODEID+n)");
  EXPECT_EQ(refused(edited("HighLimit=0xFFFF", "HighLimit=0x10000")).message(),
            "x.eds:39: [1017] HighLimit: 0x10000 is outside the range of UNSIGNED16");
  EXPECT_EQ(refused(edited("DataType=0x0006", "DataType=0x0006x")).message(),
            "x.eds:35: [1017] DataType: \"0x0006x\" is not a number from 0 to 65535");
  EXPECT_EQ(refused(edited("DataType=0x0006", "DataType=0x0017")).message(),
            "x.eds:35: [1017] DataType: 0x0017 is not a CiA 301 basic data type");
  EXPECT_EQ(refused(edited("defaultvalue=-5", "defaultvalue=-40000")).message(),
            "x.eds:62: [2000] DefaultValue: -40000 is outside the range of INTEGER16");
  EXPECT_EQ(refused(edited("SubNumber=2", "SubNumber=3")).message(),
            "x.eds:41: [1018] SubNumber: says 3, the file has 2 sub-objects [1018subN]");
  EXPECT_EQ(refused(edited("AccessType=rw\n", "AccessType=rx\n")).message(),
            "x.eds:36: [1017] AccessType: \"rx\" is none of ro, wo, rw, rwr, rww, const");
  EXPECT_EQ(refused(edited("PDOMapping=1", "PDOMapping=2")).message(),
            "x.eds:31: [1001] PDOMapping: \"2\" is not a number from 0 to 1");
}

TEST(EdsReader, DuplicateKeysAndSections) {
  EXPECT_EQ(
      refused(edited("AccessType=ro\nPDOMapping=1", "AccessType=ro\nAccessType=rw\nPDOMapping=1"))
          .message(),
      "x.eds:31: [1001] AccessType: key given twice (first on line 30)");
  EXPECT_EQ(refused(edited("[2000]", "[1001]\nParameterName=again\n\n[2000]")).message(),
            "x.eds:58: [1001] section given twice (first on line 27)");
  // inih would join an indented line to the key before it: refused rather than guessed at.
  EXPECT_EQ(refused(edited("AccessType=ro\n", "AccessType=ro\n  rw\n")).message(),
            "x.eds:31: [1001] AccessType: an indented line would continue the value of the line "
            "before; CiA 306 has no continuation lines");
}

TEST(EdsReader, SubObjectWithoutParent) {
  const EdsError e =
      refused(kGood + "\n[1017sub1]\nParameterName=x\nDataType=0x0005\nAccessType=ro\n");
  EXPECT_EQ(e.message(),
            "x.eds:64: [1017sub1] sub-object of 0x1017, which is a VAR (ObjectType 0x7)");
  const EdsError orphan =
      refused(kGood + "\n[1019sub0]\nParameterName=x\nDataType=0x0005\nAccessType=ro\n");
  EXPECT_EQ(orphan.message(),
            "x.eds:64: [1019sub0] sub-object without its object: there is no section [1019]");
}

TEST(EdsReader, MissingKeysAndSyntax) {
  EXPECT_EQ(refused(edited("ParameterName=Error register\n", "")).message(),
            "x.eds:27: [1001] ParameterName: missing");
  EXPECT_EQ(
      refused(edited("DataType=0x0005\nAccessType=ro\nPDOMapping=1", "AccessType=ro\nPDOMapping=1"))
          .message(),
      "x.eds:27: [1001] DataType: missing");
  EXPECT_EQ(refused(edited("[1017]", "[1017")).message(),
            "x.eds:33: not a [section], a key=value line or a comment");
}

TEST(EdsReader, LongLinesAreRefusedNotCut) {
  // Debian's libinih reads at most 199 characters of a line and would take the rest as a line of
  // its own.
  const std::string name(300, 'n');
  const EdsError e = refused(edited("ParameterName=Error register", "ParameterName=" + name));
  EXPECT_EQ(e.line, 28);
  EXPECT_NE(e.reason.find("line of 315 characters"), std::string::npos) << e.message();
}

}  // namespace
}  // namespace gantry::canopen::eds
