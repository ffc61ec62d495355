#!/usr/bin/env bash
# Mutation testing by hand-picked mutants: applies each deliberate mutation
# below to the tree, one at a time, runs the test that should catch it, and
# reports it killed (the test failed) or survived (it passed: the test has
# no teeth for that bug). The tree is restored after each mutant.
#
#   tools/mutants.sh            # every mutant (~1–2 min each: a rebuild and one test)
#   tools/mutants.sh cone       # only mutants whose name contains "cone"
#   tools/mutants.sh shader     # only the shader mutants
#
# Needs a clean work tree (it edits and restores files with git). Exits 1
# if a mutant survives or does not apply. Each mutant was killed when it
# was added (its commit says which check catches it and that the check
# before did not). A mutant of a file under shaders/ rebuilds the
# committed SPIR-V first (`cargo run --release --features shader-compiler
# --example build_spirv`: needs the shader compiler, cmake and ninja, so
# a first run builds shaderc), and shaders/spirv/ is restored with it. A
# shader mutant whose SPIR-V loses a binding (the compiler dropped the
# code that read it) is refused by reflection, not by a test: it counts as
# not built.
set -u
cd "$(dirname "$0")/.."
if [ -n "$(git status --porcelain --untracked-files=no)" ]; then
  echo "tools/mutants.sh: the work tree has changes; commit or stash them first" >&2
  exit 2
fi
ONLY=${1:-}

# name | file | perl substitution (applied to the whole file) | test command
MUTANTS=$(cat <<'LIST'
cone trace: opaque threshold 0|src/passes/cone_trace.rs|s/job\.params\.step, job\.params\.opaque,/job.params.step, 0.0,/|cargo test --release --test anisotropic thin_pillars
directional f64: back child dropped|src/voxel/directional.rs|s/\(-front\)\.exp\(\) \* \(-back\)\.exp\(\)/(-front).exp()/|cargo test --release --test anisotropic directional_levels
hard cases: empty case passes|src/hard_cases/mod.rs|s/^.*Ok\(Ok\(checks\)\) if checks\.is_empty\(\).*\n//m|cargo test --release --test hard_cases a_case_fails
upsample: depth sigma doubled|src/passes/upsample.rs|s/eye\.extend\(DEPTH_SIGMA\)/eye.extend(DEPTH_SIGMA * 2.0)/|cargo test --release --test hard_cases every_hard_case_holds
upsample twin: normal power 4|src/occlusion/upsample_twin.rs|s/\.max\(0\.0\)\.powi\(8\)/.max(0.0).powi(4)/|cargo test --release --test hard_cases every_hard_case_holds
cone twin: density x1.25|src/occlusion/twin.rs|s/let density = params\.density as f64;/let density = params.density as f64 * 1.25;/|cargo test --release --test cone_jump
voxel twin: shrunk boxes|src/voxel/twin.rs|s/triangle_box_overlap\(&v, centre, 0\.5\)/triangle_box_overlap(&v, centre, if scene.triangle_count() > 10_000 { 0.49 } else { 0.5 })/|cargo test --release --test voxelize real_meshes
env angles: cos rounded 1/1024|src/passes/env_tables.rs|s/\[d\.y as f32, sin_t as f32,/[(d.y as f32 * 1024.0).round() \/ 1024.0, sin_t as f32,/|cargo test --release --test irradiance prefilter
env angles: cos rounded 1/16384|src/passes/env_tables.rs|s/\[d\.y as f32, sin_t as f32,/[(d.y as f32 * 16384.0).round() \/ 16384.0, sin_t as f32,/|cargo test --release --test sectors
gltf: links out of the folder|src/scene/gltf_load.rs|s/leaves_folder\(real_folder\.as_deref\(\), &file\) \{/leaves_folder(real_folder.as_deref(), &file).and(None::<PathBuf>) {/|cargo test --release --lib buffer_links
gltf: a node with two parents|src/scene/gltf_load.rs|s/if nodes\[c\.index\(\)\]\.parent\.replace\(n\.index\(\)\)\.is_some\(\)/if { nodes[c.index()].parent = Some(n.index()); false }/|cargo test --release --lib an_off_scene_cycle
outputs: devices accepted|src/app/output.rs|s/if let Some\(what\) = crate::error::not_a_regular_file\(&target, "a file"\)/if let Some(what) = None::<String>/|cargo test --release --lib outputs_are_refused
sweep: torn row kept|src/accuracy/sweep.rs|s/if !text\.is_empty\(\) && !text\.ends_with/if false && !text.ends_with/|cargo test --release --lib torn
env: coarse files not refined|src/env/exr_io.rs|s/Ok\(EnvMap \{ name, width, height, texels, clamp \}\.refined\(\)\)/Ok(EnvMap { name, width, height, texels, clamp })/|cargo test --release --lib coarse_files
shader cone trace: V = 1|shaders/cone_trace.glsl|s/^    return 1\.0 - occ;$/    return 1.0 - occ * 1e-30;/mg|cargo test --release --test tracer_truth
shader cone trace: V = 0|shaders/cone_trace.glsl|s/^    return 1\.0 - occ;$/    return occ * 1e-30;/mg|cargo test --release --test tracer_truth
shader cone trace: extinction x1.5|shaders/cone_trace.glsl|s/return 1\.0 - exp\(-max\(s, 0\.0\) \* step_factor \* c\);/return 1.0 - exp(-max(s, 0.0) * step_factor * c * 1.5);/|cargo test --release --test tracer_truth
shader pyramid: back child dropped along y|shaders/voxel_directional.glsl|s/t\.y \+= exp\(-c\[u \+ 4 \* v\]\.y - c\[u \+ 2 \+ 4 \* v\]\.y\);/t.y += exp(-c[u + 4 * v].y);/|cargo test --release --test dynamic
shader resolve: light visibility dropped|shaders/resolve.comp|s/light_e \+= v \* el \* light_radiance/light_e += el * light_radiance/|cargo test --release --test resolve_twin
shader tonemap: 2.51 to 2.52|shaders/tonemap.comp|s/\(2\.51 \* x/(2.52 * x/|cargo test --release --test tonemap_formula
shader downsample: ties to the later pixel|shaders/gbuffer_downsample.comp|s/if \(d < best\)/if (d <= best)/|cargo test --release --test downsample_twin
LIST
)

total=0 killed=0 survived=0 broken=0
while IFS='|' read -r name file subst test; do
  [ -z "$name" ] && continue
  case "$name" in *"$ONLY"*) ;; *) continue ;; esac
  total=$((total + 1))
  before=$(sha1sum "$file")
  perl -0pi -e "$subst" "$file"
  if [ "$(sha1sum "$file")" = "$before" ]; then
    broken=$((broken + 1)); printf '%-10s %s (the substitution matched nothing in %s)\n' "NO-APPLY" "$name" "$file"
    continue
  fi
  restore=("$file")
  build=true
  case "$file" in shaders/*)
    restore+=(shaders/spirv)
    build="cargo run --release --features shader-compiler --example build_spirv" ;;
  esac
  if ! bash -c "$build" > /tmp/dirocc-mutant.log 2>&1; then
    broken=$((broken + 1)); verdict=NO-BUILD
  elif timeout 900 bash -c "$test" >> /tmp/dirocc-mutant.log 2>&1; then
    survived=$((survived + 1)); verdict=SURVIVED
  elif grep -q -e "could not compile" -e "bindings must be numbered" /tmp/dirocc-mutant.log; then
    # A mutant that does not build (or whose SPIR-V lost a binding)
    # proves nothing about the tests.
    broken=$((broken + 1)); verdict=NO-BUILD
  else
    killed=$((killed + 1)); verdict=killed
  fi
  git checkout -- "${restore[@]}"
  printf '%-10s %s  (%s)\n' "$verdict" "$name" "$test"
done <<< "$MUTANTS"
echo
echo "mutants: $total, killed: $killed, survived: $survived, did not apply or build: $broken"
[ $survived -eq 0 ] && [ $broken -eq 0 ]
