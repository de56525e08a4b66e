#!/bin/sh
# The README's texture-bake figures: CPU time (user + sys, /usr/bin/time) of `slidecast bake`
# with one thread on scenes/plane.toml's lamp and slide, with a SIZE^2 [[texture]] (default
# 4 x 4 samples), shadows off and on, for each binary given, onto two floors:
#   plane: plane.toml's own tilted 30 x 24 m plane (about 11 % of the texels lit);
#   sheet: a flat 14 x 14 m sheet at z = 0, the very sheet Blender bakes (about 51 % lit);
# interleaved with Blender 3.4's Cycles bake of the sheet (its CPU time over the bake alone,
# BAKE_CPU_SECONDS), 3 rounds. Then the hump (scenes/texture_hump.toml, real shadows) with each
# binary, and the 8-bit comparison of Blender's bake on a 10 x 10-quad sheet against the last
# binary's bake of the same job (docs/demo.png, g = 1, ambient 0, 512^2).
#   sh benches/texture_figures.sh BINARY... > figures.txt
set -e
root=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d)
floor() { # $1 job: the floor's lines as in plane.toml, or the sheet's
  if [ "$1" = sheet ]; then
    sed 's/^normal = \[0.1, -0.15, 1\]/normal = [0, 0, 1]/; s/^size = \[30, 24\]/size = [14, 14]/' "$root/scenes/plane.toml"
  else
    cat "$root/scenes/plane.toml"
  fi
}
for s in 512 1024 2048 4096; do
  for job in plane sheet; do
    for sh in false true; do
      { floor $job; printf 'shadows = %s\n\n[[texture]]\nsurface = "floor"\nsize = [%d, %d]\n' $sh $s $s; } > "$tmp/${job}_${s}_$sh.toml"
    done
  done
done
cpu() { /usr/bin/time -f "%U %S" "$@" 2>&1 >/dev/null | tail -1 | awk '{printf "%.3f", $1 + $2}'; }
for round in 1 2 3; do
  for s in 512 1024 2048 4096; do
    for b in "$@"; do
      for job in plane sheet; do
        for sh in false true; do
          echo "round $round size $s $job shadows $sh $b cpu $(RAYON_NUM_THREADS=1 cpu "$b" bake -q "$tmp/${job}_${s}_$sh.toml" -o "$tmp/o.glb")"
        done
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
# the 8-bit comparison: the same job for both (the sheet, the demo picture, pure slide colour)
for b in "$@"; do last=$b; done
{ floor sheet | sed "s|^size = \[4, 3\]|size = [4, 3]\nimage = \"$root/docs/demo.png\"|"
  printf 'shadows = false\nbrightness = 1\n\n[[texture]]\nsurface = "floor"\nsize = [512, 512]\nbase = "white"\nambient = 0\n'; } > "$tmp/compare.toml"
"$last" bake -q "$tmp/compare.toml" -o "$tmp/compare.glb"
blender -b --factory-startup --python "$root/benches/blender_texture_bake.py" -- 512 --quads 10 \
  --slide "$root/docs/demo.png" --out "$tmp/blender.png" --compare "$tmp/compare.floor.png" 2>/dev/null |
  grep -E "UV_ERROR|IMAGE_DIFF|BLENDER_IMAGE"
rm -rf "$tmp"
