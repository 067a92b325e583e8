#!/usr/bin/env python3
"""The HTML reports in a real browser: `fairmesh compare A B --html` and `fairmesh run
--report-html` opened by headless Chromium (Debian's chromium). Checks that the page is
self-contained well-formed markup, that Chromium renders it without console errors and with
the same elements it was given, that the screenshot is not blank and shows the charts'
colours, and that every SVG histogram holds the counts `compare --json` reports (and the
timing bars the seconds of the JSON run report).

Usage: test_html_report.py FAIRMESH SAMPLES_DIR WORK_DIR [CHROMIUM]
Exit 0 pass, 1 fail, 77 skip (no Chromium). Python standard library only.
"""
import json
import os
import shutil
import struct
import subprocess
import sys
import xml.etree.ElementTree as ET
import zlib

SVG = "{http://www.w3.org/2000/svg}"
COLOR_A, COLOR_B = (0x1F, 0x77, 0xB4), (0xFF, 0x7F, 0x0E)  # report_html.cpp's series colours


def fail(message):
    print("FAIL: " + message)
    sys.exit(1)


def check(condition, message):
    if not condition:
        fail(message)


def fairmesh(binary, *args):
    r = subprocess.run([binary, "-q", *args], capture_output=True, text=True)
    check(r.returncode == 0, f"fairmesh {' '.join(args)} exited {r.returncode}: {r.stderr}")
    return r.stdout


def make_inputs(binary, samples, work):
    """A noisy CAD cube and its denoised version (same connectivity), in file names that
    need escaping in HTML."""
    cube = os.path.join(samples, "data", "meshes", "cube-meshed.off")
    noisy = os.path.join(work, "noisy <cube> & 'A'.off")
    denoised = os.path.join(work, 'denoised "B".off')
    fairmesh(binary, "noise", cube, noisy, "--sigma", "0.3", "--seed", "5")
    fairmesh(binary, "denoise", noisy, denoised)
    return cube, noisy, denoised


def parse_page(path):
    """The page as XML (the writer emits well-formed markup; this also proves every text
    and attribute was escaped) and its histograms: {(mesh, distribution, series): counts}."""
    with open(path, encoding="utf-8") as f:
        text = f.read()
    check(text.startswith("<!DOCTYPE html>"), "the page does not start with <!DOCTYPE html>")
    try:
        root = ET.fromstring(text[len("<!DOCTYPE html>"):])
    except ET.ParseError as e:
        fail(f"{path} is not well-formed: {e}")
    for tag in ("script", "link", "img", "iframe", "object"):
        check(not list(root.iter(tag)), f"the page has a <{tag}> element (it must be self-contained)")
    for el in root.iter():
        for key in ("src", "href"):
            value = el.get(key)
            check(value is None or value.startswith("#"), f"external reference {key}={value}")
    return text, root, histograms_of(root)


def histograms_of(root):
    out = {}
    for svg in root.iter(SVG + "svg"):
        if svg.get("class") != "histogram":
            continue
        for g in svg.iter(SVG + "g"):
            if g.get("class") != "series":
                continue
            bins = [r for r in g.iter(SVG + "rect") if r.get("class") == "bin"]
            check([int(r.get("data-bin")) for r in bins] == list(range(len(bins))),
                  "histogram bins out of order")
            key = (int(svg.get("data-mesh")), svg.get("data-distribution"), g.get("data-series"))
            out[key] = [int(r.get("data-count")) for r in bins]
    return out


def json_histograms(report):
    out = {}
    for m in report["meshes"]:
        for name, series in m["histograms"].items():
            for s, h in series.items():
                out[(m["index"], name, s)] = h["counts"]
    return out


def chromium_render(chromium, page, png):
    """Screenshot and the DOM Chromium built, with its log (console messages) on stderr."""
    env = dict(os.environ, DBUS_SESSION_BUS_ADDRESS="disabled:")
    r = subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu",
                        "--enable-logging=stderr", "--v=0", "--hide-scrollbars",
                        "--window-size=1280,1700", "--screenshot=" + png, "--dump-dom",
                        "file://" + os.path.abspath(page)],
                       capture_output=True, text=True, env=env, timeout=120)
    check(r.returncode == 0, f"chromium exited {r.returncode}: {r.stderr[-2000:]}")
    console = [line for line in r.stderr.splitlines() if ":CONSOLE" in line]
    check(not console, "console messages while rendering: " + "; ".join(console))
    check(os.path.getsize(png) > 0, "no screenshot written")
    return r.stdout


def read_png(path):
    """(width, height, rows of (r, g, b) tuples) of an 8-bit RGB or RGBA PNG."""
    with open(path, "rb") as f:
        data = f.read()
    check(data[:8] == b"\x89PNG\r\n\x1a\n", "the screenshot is not a PNG")
    pos, idat, header = 8, b"", None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        chunk = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", chunk)
        elif kind == b"IDAT":
            idat += chunk
        pos += 12 + length
    width, height, depth, color_type = header[:4]
    check(depth == 8 and color_type in (2, 6), f"unexpected PNG format {depth}/{color_type}")
    channels = 3 if color_type == 2 else 4
    raw, stride, rows, prev = zlib.decompress(idat), width * channels, [], bytearray(width * channels)
    for y in range(height):
        kind, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - channels] if i >= channels else 0
            b, c = prev[i], prev[i - channels] if i >= channels else 0
            if kind == 1:
                line[i] = (line[i] + a) & 255
            elif kind == 2:
                line[i] = (line[i] + b) & 255
            elif kind == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append([tuple(line[x * channels:x * channels + 3]) for x in range(width)])
        prev = line
    return width, height, rows


def check_screenshot(png):
    width, height, rows = read_png(png)
    pixels = [p for row in rows for p in row]
    inked = sum(1 for p in pixels if p != (255, 255, 255)) / len(pixels)
    colours = set(pixels)
    print(f"screenshot {width}x{height}: {100 * inked:.1f} % non-white, {len(colours)} colours")
    check(inked > 0.03, f"the screenshot is nearly blank ({100 * inked:.2f} % non-white)")
    check(len(colours) > 50, f"the screenshot has only {len(colours)} colours")
    for name, rgb in (("A", COLOR_A), ("B", COLOR_B)):
        count = sum(1 for p in pixels if p == rgb)
        check(count >= 100, f"the legend colour of {name} {rgb} shows in {count} pixels only")


def check_dom(dom, root):
    """Chromium's DOM has every histogram bar and data-count the file has (nothing
    dropped or re-nested by the parser)."""
    expected = sum(1 for r in root.iter(SVG + "rect") if r.get("class") == "bin")
    got = dom.count('class="bin"')
    check(got == expected, f"Chromium's DOM has {got} histogram bins, the file {expected}")
    check(dom.count("data-count=") == expected, "data-count attributes lost in Chromium's DOM")


def test_compare(binary, chromium, noisy, denoised, work):
    report = json.loads(fairmesh(binary, "compare", noisy, denoised, "--json"))
    page = os.path.join(work, "compare & report.html")
    fairmesh(binary, "compare", noisy, denoised, "--html", page)
    text, root, bars = parse_page(page)
    expected = json_histograms(report)
    check(set(expected) == set(bars), f"histograms: JSON {sorted(expected)}, HTML {sorted(bars)}")
    distributions = {k[1] for k in expected}
    check(distributions == {"min_angle_deg", "radius_ratio", "distance", "normal_error_deg"},
          f"distributions {distributions}")
    for key, counts in expected.items():
        check(bars[key] == counts, f"histogram {key}: HTML {bars[key]}, JSON {counts}")
    faces = report["meshes"][0]["a"]["faces"]
    check(sum(expected[(0, "min_angle_deg", "a")]) == faces, "min-angle counts do not sum to #F")
    check("noisy &lt;cube&gt; &amp; &#39;A&#39;.off" in text, "file name A not escaped")
    png = os.path.join(work, "compare.png")
    check_dom(chromium_render(chromium, page, png), root)
    check_screenshot(png)
    print(f"compare report: {len(bars)} histograms, {sum(map(sum, bars.values()))} counts match")


def test_run(binary, noisy, work):
    out, page, js = (os.path.join(work, n) for n in ("run_out.off", "run.html", "run.json"))
    fairmesh(binary, "run", "--stage", "denoise", "--stage", "simplify:ratio=0.5", noisy, out,
             "--report", js, "--report-html", page)
    with open(js) as f:
        report = json.load(f)
    _, root, bars = parse_page(page)
    seconds = [float(r.get("data-seconds")) for r in root.iter(SVG + "rect")
               if r.get("class") == "bar"]
    expected = [s["seconds"] for m in report["meshes"] for s in m["stages"]]
    check(len(seconds) == len(expected) == 2, f"timing bars {seconds}, stages {expected}")
    for got, want in zip(seconds, expected):
        check(abs(got - want) <= 1e-8 * max(1.0, want), f"timing bar {got} s, report {want} s")
    check({k[1] for k in bars} == {"min_angle_deg", "radius_ratio", "distance"},
          f"run report distributions {sorted(bars)} (simplify changed the connectivity)")
    faces = sum(bars[(0, "min_angle_deg", "b")])
    check(faces == report["meshes"][0]["stages"][1]["metrics"]["output_faces"],
          "the output's min-angle counts do not sum to simplify's output_faces")
    print(f"run report: {len(seconds)} timing bars, {len(bars)} histograms")


def main():
    if len(sys.argv) < 4:
        fail(__doc__)
    binary, samples, work = sys.argv[1:4]
    chromium = sys.argv[4] if len(sys.argv) > 4 else shutil.which("chromium")
    if not chromium or not os.access(chromium, os.X_OK):
        print("SKIP: chromium is not installed (scripts/setup.sh installs it)")
        sys.exit(77)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    _, noisy, denoised = make_inputs(binary, samples, work)
    test_compare(binary, chromium, noisy, denoised, work)
    test_run(binary, noisy, work)
    print("PASS")


if __name__ == "__main__":
    main()
