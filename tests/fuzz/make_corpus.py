#!/usr/bin/python3
"""Writes the seed corpora of tests/fuzz/corpus/ (run with Debian's /usr/bin/python3: numpy, torch).

Small, valid, minimal examples; the fuzzer mutates them. Not made here: fuzz_project's seeds
(empty_project.reef = `reefsearch new` then, with the sqlite3 shell, PRAGMA journal_mode=DELETE;
PRAGMA page_size=512; VACUUM, which shrinks it to 23 KB; foreign.sqlite = another program's
database) and the regress_* inputs, which are findings of run_fuzz.sh kept after their fix."""
import collections, io, json, os, struct, sys
import numpy as np
import torch

root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")

def out(target, name, data):
    os.makedirs(os.path.join(root, target), exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(root, target, name), "wb") as f:
        f.write(data)

def npy(arr, **kw):
    b = io.BytesIO()
    np.lib.format.write_array(b, arr, allow_pickle=False, **kw)
    return b.getvalue()

# --- .npy: every supported dtype, 0-d, empty, 1-d, 2-d, version 2.0 header -------------------------
out("fuzz_npy", "f4_2x3.npy", npy(np.arange(6, dtype="<f4").reshape(2, 3)))
out("fuzz_npy", "f8_3.npy", npy(np.array([0.5, -1.25, 1e300], dtype="<f8")))
out("fuzz_npy", "i4_2x2.npy", npy(np.array([[1, -2], [3, 2**31 - 1]], dtype="<i4")))
out("fuzz_npy", "i8_2.npy", npy(np.array([-(2**40), 7], dtype="<i8")))
out("fuzz_npy", "u1_4.npy", npy(np.array([0, 1, 254, 255], dtype="|u1")))
out("fuzz_npy", "f4_scalar.npy", npy(np.array(3.5, dtype="<f4")))
out("fuzz_npy", "f4_0x4.npy", npy(np.zeros((0, 4), dtype="<f4")))
out("fuzz_npy", "f8_v2.npy", npy(np.ones((1, 2, 2), dtype="<f8"), version=(2, 0)))

# --- JSON ------------------------------------------------------------------------------------------
docs = {
    "null.json": "null",
    "scalars.json": '[true,false,null,0,-0,1.5e-3,9223372036854775807,-9223372036854775808,"x"]',
    "object.json": '{"model":"resnet18","dim":512,"params":{"k":[1,2,3],"w":0.25},"name":"caf\\u00e9 \\ud83d\\udc1f"}',
    "escapes.json": '"\\"\\\\\\/\\b\\f\\n\\r\\t\\u0000"',
    "nested.json": "[[[[[[[[{\"a\":[{}]}]]]]]]]]",
    "safetensors_header.json": '{"__metadata__":{"format":"pt"},"w":{"dtype":"F32","shape":[2,2],"data_offsets":[0,16]}}',
    "pretty.json": json.dumps({"clusters": [{"id": 1, "size": 3}, {"id": 2, "size": 0}], "ratio": 0.42}, indent=2),
}
for name, text in docs.items():
    out("fuzz_json", name, text)

# --- weights: safetensors, torch zip, torch legacy (".seed" suffix: seeds, not weights to use) -------------------------------------------------
def safetensors(tensors, metadata=None):
    header, blobs, off = {}, [], 0
    if metadata:
        header["__metadata__"] = metadata
    for name, (dtype, shape, raw) in tensors.items():
        header[name] = {"dtype": dtype, "shape": shape, "data_offsets": [off, off + len(raw)]}
        blobs.append(raw)
        off += len(raw)
    h = json.dumps(header, separators=(",", ":")).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    return struct.pack("<Q", len(h)) + h + b"".join(blobs)

out("fuzz_weights", "tiny.safetensors.seed", safetensors({
    "conv.weight": ("F32", [2, 1, 1, 1], np.array([1.0, -2.0], "<f4").tobytes()),
    "bn.num_batches_tracked": ("I64", [], np.array(5, "<i8").tobytes()),
    "half": ("F16", [2], np.array([0.5, 2.0], "<f2").tobytes()),
    "bf": ("BF16", [1], b"\x80\x3f"),
    "flag": ("BOOL", [2], b"\x01\x00"),
    "u8": ("U8", [3], b"\x01\x02\x03"),
}, {"format": "pt"}))
out("fuzz_weights", "empty.safetensors.seed", safetensors({}))

sd = collections.OrderedDict()
sd["conv1.weight"] = torch.arange(8, dtype=torch.float32).reshape(2, 1, 2, 2)
sd["bn1.running_mean"] = torch.tensor([0.5, -0.5])
sd["bn1.num_batches_tracked"] = torch.tensor(3)
sd["fc.bias"] = torch.zeros(3, dtype=torch.float64)
sd["h"] = torch.tensor([1.5], dtype=torch.float16)
sd["view"] = torch.arange(6, dtype=torch.float32)[2:5]  # a view: storage offset
b = io.BytesIO(); torch.save(sd, b); out("fuzz_weights", "tiny_zip.pth.seed", b.getvalue())
b = io.BytesIO(); torch.save({"state_dict": {"module.w": torch.ones(2, 2)}}, b)
out("fuzz_weights", "checkpoint_zip.pth.seed", b.getvalue())
b = io.BytesIO(); torch.save(sd, b, _use_new_zipfile_serialization=False)
out("fuzz_weights", "tiny_legacy.pth.seed", b.getvalue())

# --- labels CSV ------------------------------------------------------------------------------------
out("fuzz_labels", "header.csv", "sequence_id,class\n1,fish\n2,coral\n3,\"sea, urchin\"\n")
out("fuzz_labels", "noheader_crlf.csv", "10,fish\r\n11,\"say \"\"hi\"\"\"\r\n")
out("fuzz_labels", "extra_columns.csv", "sequence_id,class,note\n7,sand,\"multi\nline\"\n8,rock,\n")

for t in sorted(os.listdir(root)):
    files = os.listdir(os.path.join(root, t))
    size = sum(os.path.getsize(os.path.join(root, t, f)) for f in files)
    print(f"{t}: {len(files)} files, {size} bytes")
