# The add-on's ctypes structs (plugins/blender/fairmesh_blender/fmlib.py) against
# the C compiler's layout of fairmesh.h:
#   python3 test_ctypes_layout.py CC INCLUDE_DIR PLUGIN_DIR WORK_DIR
# For every ctypes.Structure of fmlib (class MeshInfo <-> fm_mesh_info), the member
# names in fairmesh.h's order, then each member's offsetof/sizeof and the struct's
# sizeof as a small C program compiled with CC prints them. Exit status 0 pass,
# 1 failure, 77 skipped (no numpy: fmlib imports it).
import ctypes
import os
import re
import subprocess
import sys

try:
    import numpy  # noqa: F401  (fmlib needs it)
except ImportError:
    print("SKIP: numpy missing (apt-get install python3-numpy)")
    sys.exit(77)

from bindings_common import check, failures, load_fmlib  # noqa: E402

CC, INCLUDE, PLUGIN, WORK = sys.argv[1:5]
HEADER = os.path.join(INCLUDE, "fairmesh", "fairmesh.h")
fmlib = load_fmlib(PLUGIN)


def c_name(cls):
    return "fm_" + re.sub(r"(?<!^)(?=[A-Z])", "_", cls.__name__).lower()


def header_members(text, struct):
    """Member names of `typedef struct STRUCT { ... } STRUCT;`, in order."""
    m = re.search(r"typedef struct %s \{(.*?)\} %s;" % (struct, struct), text, re.S)
    if not m:
        return None
    body = re.sub(r"/\*.*?\*/", "", m.group(1), flags=re.S)
    body = re.sub(r"//[^\n]*", "", body)
    names = []
    for decl in body.split(";"):
        decl = decl.strip()
        if not decl:
            continue
        # "double min, max" -> the type, then the declarators
        first, *rest = decl.split(",")
        for d in [first.split()[-1]] + rest:
            d = re.sub(r"\[.*?\]", "", d).strip().lstrip("*")
            names.append(d)
    return names


structs = [c for c in vars(fmlib).values()
           if isinstance(c, type) and issubclass(c, ctypes.Structure)
           and "_fields_" in c.__dict__]
check(len(structs) >= 10, "fmlib defines the ctypes structs (found %d)" % len(structs))
header = open(HEADER).read()
lines = ['#include <stddef.h>', '#include <stdio.h>', '#include "fairmesh/fairmesh.h"',
         "int main(void) {"]
for cls in structs:
    name = c_name(cls)
    members = header_members(header, name)
    fields = [f[0] for f in cls._fields_]
    check(members is not None, "%s: fairmesh.h has struct %s" % (cls.__name__, name))
    if members is None:
        continue
    check(fields == members, "%s: ctypes fields %s == fairmesh.h members %s"
          % (cls.__name__, fields, members))
    lines.append('  printf("%s %%zu\\n", sizeof(%s));' % (name, name))
    for f in fields:
        if f in members:
            lines.append('  printf("%s.%s %%zu %%zu\\n", offsetof(%s, %s), sizeof(((%s*)0)->%s));'
                         % (name, f, name, f, name, f))
lines += ["  return 0;", "}"]

os.makedirs(WORK, exist_ok=True)
source, program = os.path.join(WORK, "layout.c"), os.path.join(WORK, "layout")
with open(source, "w") as out:
    out.write("\n".join(lines) + "\n")
subprocess.run([CC, "-std=c99", "-I", INCLUDE, source, "-o", program], check=True)
c_layout = {}
for line in subprocess.run([program], check=True, capture_output=True,
                           text=True).stdout.splitlines():
    key, *numbers = line.split()
    c_layout[key] = [int(n) for n in numbers]

for cls in structs:
    name = c_name(cls)
    if name not in c_layout:
        continue
    check(ctypes.sizeof(cls) == c_layout[name][0],
          "sizeof(%s): ctypes %d, C %d" % (name, ctypes.sizeof(cls), c_layout[name][0]))
    for f, kind in cls._fields_:
        key = "%s.%s" % (name, f)
        if key not in c_layout:
            continue
        got = [getattr(cls, f).offset, ctypes.sizeof(kind)]
        check(got == c_layout[key], "%s: ctypes offset/size %s, C %s" % (key, got, c_layout[key]))

print("%d structs, %d fields checked" % (len(structs), len(c_layout) - len(structs)))
if failures:
    print("%d failure(s)" % len(failures))
    sys.exit(1)
print("ctypes layouts equal fairmesh.h's")
