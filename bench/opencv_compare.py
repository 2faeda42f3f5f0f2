#!/usr/bin/env python3
"""Per-frame time of sortie's vision tasks beside the same operations in OpenCV, on the
same 720x480 frames, one thread each, in one run.

    python3 bench/opencv_compare.py       # creates bench/.venv, installs opencv-python-headless

The frames come from `sortie vision synth` (seed 1, jitter 3 px: the sequence that
`benches/vision.rs` generates in process). sortie's figures are the criterion medians of
`cargo bench --bench vision`; OpenCV's are medians over the same frames with
cv2.setNumThreads(1). Ratio = OpenCV time / sortie time (above 1: sortie is faster).

Then registration across a change of viewpoint on real images: the Oxford graffiti pair
graf1 -> graf3 (tests/data/graffiti, 40 degrees), the mean error at the four image corners
against the set's own homography, for `sortie vision homography` (several RANSAC seeds)
beside OpenCV's ORB + BFMatcher ratio test + findHomography (RANSAC) in the same run.
    python3 bench/opencv_compare.py --graffiti    # that part alone
"""

import os
import re
import statistics
import subprocess
import sys
import time
import venv_setup

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FRAMES = os.path.join(ROOT, "target", "opencv_frames")
REPS = 30


def median_time(fn, reps=REPS):
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def opencv_times():
    import cv2
    import numpy as np

    cv2.setNumThreads(1)
    names = sorted(f for f in os.listdir(FRAMES) if f.endswith(".png"))
    frames = [cv2.imread(os.path.join(FRAMES, n), cv2.IMREAD_GRAYSCALE) for n in names]
    truth = cv2.imread(os.path.join(FRAMES, "truth", names[35]), cv2.IMREAD_GRAYSCALE)
    img, prev = frames[35], frames[34]
    out = {}

    mog = cv2.createBackgroundSubtractorMOG2(history=100, varThreshold=16, detectShadows=False)
    for f in frames[:30]:
        mog.apply(f)
    k = [30]

    def mog_step():
        mog.apply(frames[k[0]])
        k[0] = 30 if k[0] + 1 == len(frames) else k[0] + 1

    out["motion_detection_mog"] = median_time(mog_step, 100)
    out["region_labeling"] = median_time(lambda: cv2.connectedComponentsWithStats(truth, connectivity=8))

    def harris():
        r = cv2.cornerHarris(np.float32(img), 5, 3, 0.04)
        # Non-maximum suppression in a 9x9 window, as sortie does.
        peaks = (r == cv2.dilate(r, np.ones((9, 9), np.uint8))) & (r > 0.001 * r.max())
        return np.argwhere(peaks)

    out["harris_corners"] = median_time(harris)
    orb = cv2.ORB_create(nfeatures=500)
    kp = orb.detect(img, None)
    out["brief_descriptors"] = median_time(lambda: orb.compute(img, kp))
    kpa, da = orb.detectAndCompute(prev, None)
    kpb, db = orb.detectAndCompute(img, None)
    bf = cv2.BFMatcher(cv2.NORM_HAMMING)

    def ratio():
        return [m for m, n in bf.knnMatch(da, db, k=2) if m.distance < 0.8 * n.distance]

    out["match_ratio_test"] = median_time(ratio)
    good = ratio()
    src = np.float32([kpa[m.queryIdx].pt for m in good])
    dst = np.float32([kpb[m.trainIdx].pt for m in good])
    out["ransac_homography"] = median_time(lambda: cv2.findHomography(src, dst, cv2.RANSAC, 2.0))
    ref = frames[0]
    kpr, dr = orb.detectAndCompute(ref, None)

    def stabilize():
        kp2, d2 = orb.detectAndCompute(img, None)
        ms = [m for m, n in bf.knnMatch(dr, d2, k=2) if m.distance < 0.8 * n.distance]
        s = np.float32([kpr[m.queryIdx].pt for m in ms])
        d = np.float32([kp2[m.trainIdx].pt for m in ms])
        a, _ = cv2.estimateAffine2D(d, s, method=cv2.RANSAC, ransacReprojThreshold=1.5)
        return cv2.warpAffine(img, a, (img.shape[1], img.shape[0]))

    out["stabilize"] = median_time(stabilize)
    cam = np.array([[700.0, 0, 360.0], [0, 700.0, 240.0], [0, 0, 1]])

    def pose():
        kp2, d2 = orb.detectAndCompute(img, None)
        ms = [m for m, n in bf.knnMatch(da, d2, k=2) if m.distance < 0.8 * n.distance]
        a = np.float32([kpa[m.queryIdx].pt for m in ms])
        b = np.float32([kp2[m.trainIdx].pt for m in ms])
        e, mask = cv2.findEssentialMat(a, b, cam, cv2.RANSAC, 0.999, 1.0)
        return cv2.recoverPose(e, a, b, cam, mask=mask)

    out["pose_estimation"] = median_time(pose)

    # Registration across a large viewpoint change, as benches/vision.rs: frame 35 turned
    # by 45 degrees and scaled by 0.75 about the centre (bilinear, border replicated).
    warp = cv2.getRotationMatrix2D((359.5, 239.5), -45.0, 0.75)
    turned = cv2.warpAffine(img, warp, (720, 480), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    orb1500 = cv2.ORB_create(nfeatures=1500)
    out["orb_detect"] = median_time(lambda: orb1500.detectAndCompute(img, None))

    def orb_pair():
        ka, dsa = orb1500.detectAndCompute(img, None)
        kb, dsb = orb1500.detectAndCompute(turned, None)
        ms = [m for m, n in bf.knnMatch(dsa, dsb, k=2) if m.distance < 0.8 * n.distance]
        a = np.float32([ka[m.queryIdx].pt for m in ms])
        b = np.float32([kb[m.trainIdx].pt for m in ms])
        return cv2.findHomography(a, b, cv2.RANSAC, 3.0)

    out["orb_homography_pair"] = median_time(orb_pair)
    h, _ = orb_pair()
    truth = np.vstack([warp, [0, 0, 1]])
    corners = np.float32([[0, 0], [719, 0], [0, 479], [719, 479]]).reshape(-1, 1, 2)
    err = np.linalg.norm(cv2.perspectiveTransform(corners, h) - cv2.perspectiveTransform(corners, truth), axis=2)
    print(f"OpenCV ORB + BFMatcher + findHomography on the 45-degree, 0.75 pair: mean corner error {err.mean():.3f} px")
    return out


def sortie_times():
    text = subprocess.run(
        ["cargo", "bench", "--bench", "vision", "--", "--warm-up-time", "1", "--measurement-time", "3"],
        cwd=ROOT, capture_output=True, text=True, check=True,
    ).stdout
    unit = {"ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3, "s": 1.0}
    out = {}
    for name, value, u in re.findall(r"^(\w+)\s*\n?\s*time:\s+\[\S+ \S+ (\S+) (\S+)", text, re.M):
        out[name] = float(value) * unit[u]
    return out


GRAFFITI = os.path.join(ROOT, "tests", "data", "graffiti")
# H1to3p of the Oxford set (tests/data/graffiti/README.md).
GRAF_H = [[7.6285898e-01, -2.9922929e-01, 2.2567123e02],
          [3.3443473e-01, 1.0143901e00, -7.6999973e01],
          [3.4663091e-04, -1.4364524e-05, 1.0]]


def graffiti(exe):
    import cv2
    import json
    import numpy as np

    cv2.setNumThreads(1)
    a_path, b_path = os.path.join(GRAFFITI, "graf1.png"), os.path.join(GRAFFITI, "graf3.png")
    a, b = cv2.imread(a_path, cv2.IMREAD_GRAYSCALE), cv2.imread(b_path, cv2.IMREAD_GRAYSCALE)
    h, w = a.shape
    corners = np.float32([[0, 0], [w - 1, 0], [0, h - 1], [w - 1, h - 1]]).reshape(-1, 1, 2)
    truth = np.array(GRAF_H)

    def corner_error(m):
        return float(np.linalg.norm(cv2.perspectiveTransform(corners, m) - cv2.perspectiveTransform(corners, truth), axis=2).mean())

    print("graf1 -> graf3 (Oxford graffiti, 40 degrees of viewpoint), mean corner error against H1to3p")
    print("| method | matches | inliers | mean corner error | time |")
    print("|---|---|---|---|---|")
    for seed in range(4):
        t0 = time.perf_counter()
        out = subprocess.run([exe, "vision", "homography", a_path, b_path, "--format", "json", "--seed", str(seed)],
                             check=True, capture_output=True, text=True).stdout
        took = time.perf_counter() - t0
        r = json.loads(out)
        m = np.array(r["h"]).reshape(3, 3)
        print(f"| sortie vision homography --seed {seed} ({r['features']}) | {r['matches']} | {r['inliers']} | {corner_error(m):.2f} px | {took * 1e3:.0f} ms (whole process) |")
    bf = cv2.BFMatcher(cv2.NORM_HAMMING)
    for nfeatures in [500, 1500, 3000]:
        orb = cv2.ORB_create(nfeatures=nfeatures)
        for threshold in [3.0, 5.0]:
            t0 = time.perf_counter()
            ka, da = orb.detectAndCompute(a, None)
            kb, db = orb.detectAndCompute(b, None)
            ms = [m for m, n in bf.knnMatch(da, db, k=2) if m.distance < 0.8 * n.distance]
            p = np.float32([ka[m.queryIdx].pt for m in ms])
            q = np.float32([kb[m.trainIdx].pt for m in ms])
            m, mask = cv2.findHomography(p, q, cv2.RANSAC, threshold)
            took = time.perf_counter() - t0
            print(f"| OpenCV ORB({nfeatures}) + ratio 0.8 + findHomography RANSAC {threshold:g} px | {len(ms)} | {int(mask.sum())} | {corner_error(m):.2f} px | {took * 1e3:.0f} ms |")


def main():
    venv_setup.ensure(__file__, ["opencv-python-headless", "numpy"])
    subprocess.run(["cargo", "build", "--release", "--quiet"], cwd=ROOT, check=True)
    exe = os.path.join(ROOT, "target", "release", "sortie")
    if "--graffiti" in sys.argv[1:]:
        graffiti(exe)
        return
    subprocess.run([exe, "vision", "synth", "--out", FRAMES, "--frames", "40", "--seed", "1", "--jitter", "3"],
                   check=True, capture_output=True)
    cv = opencv_times()
    ours = sortie_times()
    print(f"{'task':<24} {'sortie':>10} {'OpenCV':>10} {'ratio':>7}   (per 720x480 frame, one thread)")
    for name in ours:
        s = ours[name]
        c = cv.get(name)
        row = f"{name:<24} {s * 1e3:>8.3f}ms"
        row += f" {c * 1e3:>8.3f}ms {c / s:>6.2f}x" if c else f" {'-':>10} {'-':>7}"
        print(row)
    print()
    graffiti(exe)


if __name__ == "__main__":
    main()
