#include <gtest/gtest.h>

#include <cstddef>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <cstdlib>
#include <fstream>
#include <cmath>
#include <random>

#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"
#include "core/util/json.h"
#include "core/util/memory.h"
#include "core/util/npy.h"

using namespace reef;

TEST(Npy, RoundTripF32AndF64) {
  std::string path = "/tmp/reef_util_test_a.npy";
  std::vector<float> a = {1.5f, -2.f, 3.25f, 4.f, 5.f, 6.f};
  writeNpyF32(path, {2, 3}, a.data());
  NpyArray r = readNpy(path);
  ASSERT_EQ(r.shape, (std::vector<std::int64_t>{2, 3}));
  EXPECT_EQ(r.dtype, "<f4");
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(r.data[i], a[i]);
  std::vector<double> b = {0.1, 0.2, 0.3};
  writeNpyF64(path, {3}, b.data());
  r = readNpy(path);
  ASSERT_EQ(r.shape, (std::vector<std::int64_t>{3}));
  EXPECT_EQ(r.data[1], 0.2);
}

TEST(Npy, ReadsWhatNumpyWrites) {
  const char* py = REEF_PYTHON;
  std::string cmd = std::string(py) +
                    " -c \"import numpy as np; np.save('/tmp/reef_util_np.npy', "
                    "np.arange(24, dtype=np.float32).reshape(2,3,4)); np.save('/tmp/reef_util_np1.npy', np.arange(5))\" 2>/dev/null";
  if (std::system(cmd.c_str()) != 0) GTEST_SKIP() << "no numpy in " << py;
  NpyArray r = readNpy("/tmp/reef_util_np.npy");
  ASSERT_EQ(r.shape, (std::vector<std::int64_t>{2, 3, 4}));
  EXPECT_EQ(r.data[23], 23.0);
  NpyArray r1 = readNpy("/tmp/reef_util_np1.npy");
  ASSERT_EQ(r1.shape, (std::vector<std::int64_t>{5}));
  EXPECT_EQ(r1.data[4], 4.0);
  // And numpy reads what we write.
  std::vector<float> a = {1, 2, 3, 4, 5, 6};
  writeNpyF32("/tmp/reef_util_ours.npy", {3, 2}, a.data());
  std::string check = std::string(py) +
                      " -c \"import numpy as np, sys; a = np.load('/tmp/reef_util_ours.npy'); "
                      "sys.exit(0 if a.shape == (3, 2) and a.dtype == np.float32 and a[2, 1] == 6 else 1)\"";
  EXPECT_EQ(std::system(check.c_str()), 0);
}

TEST(Npy, RejectsBadFilesWithTheirName) {
  std::string path = "/tmp/reef_util_bad.npy";
  { std::ofstream(path) << "garbage"; }
  try {
    readNpy(path);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
  }
  std::vector<float> a(100, 1.f);
  writeNpyF32(path, {10, 10}, a.data());
  std::string bytes = readFile(path);
  EXPECT_THROW(parseNpy(bytes.substr(0, bytes.size() - 8), "cut"), Error);
  EXPECT_THROW(readNpy("/tmp/definitely/not/here.npy"), Error);
}

TEST(Json, DumpsStableEscapedText) {
  Json j = Json::object().set("b", 2).set("a", "x\"y\n").set("list", Json::array().push(1.5).push(true).push(Json()));
  EXPECT_EQ(j.dump(), "{\"b\":2,\"a\":\"x\\\"y\\n\",\"list\":[1.5,true,null]}");
  j.set("b", 3);
  EXPECT_EQ(j.dump().substr(0, 7), "{\"b\":3,");
}

TEST(Job, CancelIsObservedAndThrows) {
  SilentJobContext ctx;
  EXPECT_FALSE(ctx.cancelled());
  EXPECT_NO_THROW(ctx.checkCancelled());
  ctx.cancel();
  EXPECT_TRUE(ctx.cancelled());
  EXPECT_THROW(ctx.checkCancelled(), Cancelled);
  int reports = 0;
  CallbackJobContext cb([&](std::int64_t d, std::int64_t t, const std::string&) { reports += static_cast<int>(d + t); });
  cb.report(2, 3, "x");
  EXPECT_EQ(reports, 5);
}

TEST(FileIo, AtomicWriteReplacesWholeFile) {
  std::string path = "/tmp/reef_util_atomic.txt";
  writeFileAtomic(path, "first version");
  writeFileAtomic(path, "2nd");
  EXPECT_EQ(readFile(path), "2nd");
  EXPECT_THROW(writeFileAtomic("/proc/definitely-not-writable/x", "a"), Error);
}

TEST(Json, ParsesWhatItDumpsAndRejectsGarbage) {
  Json j = Json::object()
               .set("name", "sand \"ripples\"\n")
               .set("n", static_cast<std::int64_t>(123456789012))
               .set("x", -1.25e-3)
               .set("ok", false)
               .set("list", Json::array().push(1).push(Json()).push(Json::object().set("k", "v")));
  Json back = Json::parse(j.dump());
  EXPECT_EQ(back.dump(), j.dump());
  EXPECT_EQ(back["name"].asString(), "sand \"ripples\"\n");
  EXPECT_EQ(back["n"].asInt(), 123456789012);
  EXPECT_DOUBLE_EQ(back["x"].asDouble(), -1.25e-3);
  EXPECT_EQ(back["list"][2]["k"].asString(), "v");
  EXPECT_TRUE(back["list"][1].isNull());
  EXPECT_EQ(Json::parse("\"\\u00e9\\ud83d\\ude00\"").asString(), "\xc3\xa9\xf0\x9f\x98\x80");
  for (const char* bad : {"", "{", "[1,]", "{\"a\" 1}", "tru", "\"abc", "1 2", "{\"a\":}", "[\"\\x\"]"}) {
    EXPECT_THROW(Json::parse(bad), Error) << bad;
  }
  EXPECT_THROW(Json::parse(std::string(1000, '[')), Error);
  EXPECT_THROW(back["missing"], Error);
  EXPECT_THROW(back["name"].asInt(), Error);
}

TEST(JsonStrict, ParsesDocuments) {
  Json v = Json::parse(R"( {"a": [1, -2.5e1, true, false, null], "s": "x\"\u00e9\ud83d\ude00", "n": {}} )", "t");
  ASSERT_TRUE(v.isObject());
  const auto& a = v.find("a")->items("a");
  ASSERT_EQ(a.size(), 5u);
  EXPECT_EQ(a[0].asInt("a0"), 1);
  EXPECT_DOUBLE_EQ(a[1].asNumber("a1"), -25.0);
  EXPECT_THROW(a[1].asInt("a1"), Error);
  EXPECT_TRUE(a[2].asBool("a2"));
  EXPECT_TRUE(a[4].isNull());
  EXPECT_EQ(v.find("s")->asString("s"), "x\"\xc3\xa9\xf0\x9f\x98\x80");
  EXPECT_EQ(v.find("missing"), nullptr);
  EXPECT_EQ(Json::parse("9007199254740993", "t").asInt("n"), 9007199254740993LL);
}

TEST(JsonStrict, RefusesBadInput) {
  for (const char* bad : {"", "{", "[1,]", "{\"a\":1,}", "{\"a\" 1}", "01", "1.", "-", "\"\\x\"", "\"a", "tru",
                          "{\"a\":1,\"a\":2}", "[1] 2", "\"\\ud800\"", "1e999", "{1:2}", "\"\x01\""}) {
    EXPECT_THROW(Json::parse(bad, "t"), Error) << bad;
  }
  std::string deep(100, '[');
  deep += std::string(100, ']');
  try {
    Json::parse(deep, "t");
    ADD_FAILURE() << "parsed 100 levels";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("too deep"), std::string::npos) << e.what();
  }
}

// The text goes through nlohmann/json: what it decides (numbers, UTF-8) and what we add (duplicate
// keys, depth) both hold, and every message names the document.
TEST(JsonStrict, NumbersAndTextThroughNlohmann) {
  const double third = 1.0 / 3.0;
  Json j = Json::object().set("third", third).set("tenth", 0.1).set("whole", 3.0).set("big", 1e300).set("nan", std::nan(""));
  const std::string text = j.dump();
  EXPECT_NE(text.find("\"tenth\":0.1,"), std::string::npos) << text;
  EXPECT_NE(text.find("\"whole\":3,"), std::string::npos) << text;     // an integral double as an integer
  EXPECT_NE(text.find("\"nan\":null"), std::string::npos) << text;
  Json back = Json::parse(text, "t");
  EXPECT_EQ(back["third"].asDouble(), third);  // exactly
  EXPECT_EQ(back["big"].asDouble(), 1e300);
  EXPECT_EQ(back["whole"].asInt(), 3);
  EXPECT_EQ(Json::parse("18446744073709551615", "t").asDouble(), 18446744073709551615.0);  // past int64: a double
  EXPECT_THROW(Json::parse("18446744073709551615", "t").asInt(), Error);
  // Bytes that are not UTF-8 (a Latin-1 file name) are written and read back byte for byte, in
  // strings and keys, next to real UTF-8 text; a document written before keeps its exact text.
  const std::string latin1 = "caf\xe9 \xff/\xc3\xa9.png";
  Json odd = Json::object().set("path", latin1).set(std::string("k\xe9y"), "v").set("u", "\xc3\xa9\xe2\x82\xac");
  const std::string oddText = odd.dump();
  EXPECT_NE(oddText.find("caf\xe9 \xff/"), std::string::npos);
  Json oddBack = Json::parse(oddText, "t");
  EXPECT_EQ(oddBack["path"].asString(), latin1);
  EXPECT_EQ(oddBack[std::string("k\xe9y")].asString(), "v");
  EXPECT_EQ(oddBack["u"].asString(), "\xc3\xa9\xe2\x82\xac");
  EXPECT_EQ(oddBack.dump(), oddText);
  // Still refused around such bytes: the grammar, and duplicate keys after the bytes are put back.
  EXPECT_THROW(Json::parse("{\"a\xe9\":1,", "t"), Error);
  // Doubles as earlier versions wrote them (%.9g, or %.17g when 9 digits do not read back): stored
  // records and run keys keep their text.
  EXPECT_EQ(Json(0.1).dump(), "0.1");
  EXPECT_EQ(Json(6e-4).dump(), "0.0006");
  EXPECT_EQ(Json(1e-5).dump(), "1e-05");
  EXPECT_EQ(Json(2.5e-5).dump(), "2.5e-05");
  EXPECT_EQ(Json(1.0 / 3.0).dump(), "0.33333333333333331");
  EXPECT_EQ(Json(1e20).dump(), "1e+20");
  for (const auto& c : {std::pair<const char*, const char*>{"{\"k\":1,\"k\":2}", "duplicate key 'k'"},
                                                      {"[1,", "invalid JSON at offset"}}) {
    try {
      Json::parse(c.first, "the record");
      ADD_FAILURE() << c.first;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("the record: invalid JSON"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(c.second), std::string::npos) << e.what();
    }
  }
}

TEST(JsonStrict, RandomInputNeverCrashes) {
  std::mt19937 rng(7);
  const std::string alphabet = "{}[]\":,0123456789-+.eEtrufalsn \\u\"abc";
  for (int i = 0; i < 5000; ++i) {
    std::string s;
    int n = static_cast<int>(rng() % 40);
    for (int k = 0; k < n; ++k) s += alphabet[rng() % alphabet.size()];
    try {
      Json::parse(s, "fuzz");
    } catch (const Error&) {
    }
  }
}


// keepFreedMemory (core/util/memory.h): a freed frame-sized block stays with the process (on the
// heap, reusable) instead of going back to the kernel, so the next frame does not fault it in.
#if defined(__GLIBC__)
TEST(Memory, KeepFreedMemoryKeepsAFreedFrameBufferOnTheHeap) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer replaces glibc's allocator";
#endif
  const std::size_t frame = 1920u * 1080u * sizeof(float);  // an 8 MB 1080p float map
  reef::keepFreedMemory();
  reef::keepFreedMemory();  // idempotent
  const struct mallinfo2 before = mallinfo2();
  {
    std::vector<float> map(frame / sizeof(float), 1.0f);
    const struct mallinfo2 during = mallinfo2();
    EXPECT_LT(during.hblkhd, before.hblkhd + frame) << "the block was mmap'd, not put on the heap";
  }
  const struct mallinfo2 after = mallinfo2();
  EXPECT_GE(after.fordblks, frame) << "the freed block was trimmed away";
  // The next frame reuses it: the heap does not grow.
  std::vector<float> again(frame / sizeof(float), 2.0f);
  EXPECT_LE(mallinfo2().arena, after.arena);
}
#endif
