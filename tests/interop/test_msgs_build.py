"""msgs/ as the real ROS 2 (Kilted) Python stack sees it.

Run after tests/interop/setup.sh:
    source build/interop-env.sh && .venv/bin/python -m pytest tests/interop -q

- every .msg file (hcas_msgs and the vendored standard ones) matches the Python type rosidl
  generated or shipped: field names, order and types, and constants; the .msg files are
  parsed here independently, so an edit that was not rebuilt fails;
- the vendored standard .msg files are byte-identical to those of the installed wheels;
- rclpy's serialize_message gives the hand-derived bytes of golden_cdr.json, the file the
  Rust test msgs/tests/golden_cdr.rs checks too.
"""

import importlib
import json
import re
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_share_directory
from rclpy.serialization import deserialize_message, serialize_message

ROOT = Path(__file__).resolve().parents[2]
MSGS = ROOT / "msgs"
# rclpy imports lark, which still uses modules Python 3.11 deprecates.
pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")

GOLDEN = json.loads((Path(__file__).parent / "golden_cdr.json").read_text())

# .msg primitive -> the name rosidl's Python classes use in get_fields_and_field_types().
PRIMITIVES = {
    "bool": "boolean",
    "byte": "octet",
    "char": "uint8",
    "float32": "float",
    "float64": "double",
    "string": "string",
    **{t: t for t in ("int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64")},
}


def msg_files():
    """(package, path) of every .msg file the Rust crate is generated from."""
    files = [("hcas_msgs", p) for p in sorted((MSGS / "msg").glob("*.msg"))]
    for pkg_dir in sorted(d for d in (MSGS / "ros_std").iterdir() if d.is_dir()):
        files += [(pkg_dir.name, p) for p in sorted((pkg_dir / "msg").glob("*.msg"))]
    return files


def python_type(package, msg_type):
    """A .msg field type in the spelling of get_fields_and_field_types()."""
    base, array = re.fullmatch(r"([^\[]+)(\[[^\]]*\])?", msg_type).groups()
    if base in PRIMITIVES:
        name = PRIMITIVES[base]
    elif base.startswith("string<="):
        name = base
    else:
        name = base if "/" in base else f"{package}/{base}"
    if array is None:
        return name
    size = array[1:-1]
    if size == "":
        return f"sequence<{name}>"
    if size.startswith("<="):
        return f"sequence<{name}, {size[2:]}>"
    return f"{name}[{size}]"


def parse_msg(package, path):
    """Fields [(name, python type)] and constants {name: value} of a .msg file."""
    fields, constants = [], {}
    for line in path.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        msg_type, rest = line.split(None, 1)
        if "=" in rest:
            name, value = (s.strip() for s in rest.split("=", 1))
            if msg_type == "string":
                constants[name] = value.strip("'\"")
            elif msg_type == "bool":
                constants[name] = value.lower() in ("true", "1")
            elif msg_type.startswith("float"):
                constants[name] = float(value)
            elif msg_type == "byte":  # rosidl's Python maps byte to a 1-byte bytes
                constants[name] = bytes([int(value, 0)])
            else:
                constants[name] = int(value, 0)
        else:
            fields.append((rest.split()[0], python_type(package, msg_type)))
    return fields, constants


def message_class(type_name):
    """The Python class of 'pkg/msg/Type' or 'pkg/Type'."""
    parts = type_name.split("/")
    return getattr(importlib.import_module(f"{parts[0]}.msg"), parts[-1])


def ids(files):
    return [f"{pkg}/{path.stem}" for pkg, path in files]


@pytest.mark.parametrize("package,path", msg_files(), ids=ids(msg_files()))
def test_python_type_matches_msg_file(package, path):
    cls = message_class(f"{package}/{path.stem}")
    fields, constants = parse_msg(package, path)
    assert list(cls.get_fields_and_field_types().items()) == fields
    for name, value in constants.items():
        assert getattr(cls, name) == value, name


@pytest.mark.parametrize("package,path", msg_files(), ids=ids(msg_files()))
def test_installed_msg_file_is_this_one(package, path):
    # hcas_msgs: what build/msgs-install holds (a stale build fails here); the standard
    # packages: the official files of the installed Kilted wheels.
    installed = Path(get_package_share_directory(package)) / "msg" / path.name
    assert installed.read_bytes() == path.read_bytes()


def test_cmakelists_lists_every_msg_file():
    listed = re.findall(r'"msg/(\w+)\.msg"', (MSGS / "CMakeLists.txt").read_text())
    assert sorted(listed) == sorted(p.stem for p in (MSGS / "msg").glob("*.msg"))


@pytest.mark.parametrize("package,path", msg_files(), ids=ids(msg_files()))
def test_default_message_round_trips(package, path):
    cls = message_class(f"{package}/{path.stem}")
    msg = cls()
    assert deserialize_message(serialize_message(msg), cls) == msg


def build(cls, value):
    """A message of class cls from a JSON object that names every field."""
    types = cls.get_fields_and_field_types()
    assert sorted(value) == sorted(types), f"{cls.__name__}: the value must give every field"
    msg = cls()
    for name, item in value.items():
        element = re.fullmatch(r"sequence<([\w/]+)>", types[name])
        if isinstance(item, dict):
            item = build(message_class(types[name]), item)
        elif element and "/" in element.group(1):
            item = [build(message_class(element.group(1)), e) for e in item]
        setattr(msg, name, item)
    return msg


def golden_bytes(case):
    """The case's bytes, and a mask that is False on alignment padding."""
    data, mask = bytearray(), []
    for hex_text, why in case["bytes"]:
        chunk = bytes.fromhex(hex_text)
        data += chunk
        mask += [not re.match(r"@\d+ padding", why)] * len(chunk)
    return bytes(data), mask


@pytest.mark.parametrize("case", GOLDEN["cases"], ids=[c["name"] for c in GOLDEN["cases"]])
def test_rclpy_serializes_the_golden_bytes(case):
    cls = message_class(case["type"])
    msg = build(cls, case["value"])
    expected, mask = golden_bytes(case)
    actual = serialize_message(msg)
    assert len(actual) == len(expected)
    # Fast CDR leaves alignment padding unset: compare every other byte.
    differences = [
        f"@{i - 4}: {a:02x} != {e:02x}"
        for i, (a, e, m) in enumerate(zip(actual, expected, mask))
        if m and a != e
    ]
    assert not differences, f"{case['name']}: rclpy bytes differ from the golden ones: {differences}"
    assert deserialize_message(expected, cls) == msg
