#!/bin/sh
# The README's texture-bake figures: CPU time (user + sys, /usr/bin/time) of `slidecast bake`
# with one thread on scenes/plane.toml's lamp and slide onto its plane with a SIZE^2 [[texture]],
# shadows off and on, for each binary given, interleaved with Blender 3.4's Cycles bake of the
# same job (its CPU time over the bake alone, BAKE_CPU_SECONDS), 3 rounds. Then the hump
# (scenes/texture_hump.toml, real shadows) with each binary.
#   sh benches/texture_figures.sh BINARY... > figures.txt
set -e
root=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d)
for s in 512 1024 2048 4096; do
  for sh in false true; do
    { cat "$root/scenes/plane.toml"; printf 'shadows = %s\n\n[[texture]]\nsurface = "floor"\nsize = [%d, %d]\n' $sh $s $s; } > "$tmp/plane_${s}_$sh.toml"
  done
done
cpu() { /usr/bin/time -f "%U %S" "$@" 2>&1 >/dev/null | tail -1 | awk '{printf "%.3f", $1 + $2}'; }
for round in 1 2 3; do
  for s in 512 1024 2048 4096; do
    for b in "$@"; do
      for sh in false true; do
        echo "round $round size $s shadows $sh $b cpu $(RAYON_NUM_THREADS=1 cpu "$b" bake -q "$tmp/plane_${s}_$sh.toml" -o "$tmp/o.glb")"
      done
    done
    t=$(blender -b --factory-startup --python "$root/benches/blender_texture_bake.py" -- $s 2>/dev/null | grep BAKE_CPU_SECONDS | awk '{print $2}')
    echo "round $round size $s blender cpu $t"
  done
  for b in "$@"; do
    for sh in false true; do
      sed "s/shadows = true/shadows = $sh/" "$root/scenes/texture_hump.toml" > "$tmp/hump_$sh.toml"
      echo "round $round hump shadows $sh $b cpu $(cd "$root/scenes" && RAYON_NUM_THREADS=1 cpu "$b" bake -q "$tmp/hump_$sh.toml" -o "$tmp/o.glb")"
    done
  done
done
rm -rf "$tmp"
