#!/usr/bin/env bash
# Print the packages of interfaces/ that this machine lacks, for `colcon build --base-paths`.
#
# interfaces/<pkg> holds interface packages that are not on PyPI (tf2_msgs). One is built only
# where no prefix of AMENT_PREFIX_PATH has it on its ament index (share/ament_index/
# resource_index/packages/<pkg>), this workspace's own install/ not counted: with the PyPI
# wheels (the venv) it is built into install/, a stock Jazzy install (/opt/ros/jazzy sourced)
# uses its own and builds nothing from here.
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
IFS=: read -r -a prefixes <<< "${AMENT_PREFIX_PATH:-}"
for dir in "$here"/interfaces/*/; do
  [ -f "$dir/package.xml" ] || continue
  pkg="$(basename "$dir")"
  found=no
  for prefix in "${prefixes[@]}"; do
    case "$prefix" in "$here"/install|"$here"/install/*|'') continue ;; esac
    if [ -e "$prefix/share/ament_index/resource_index/packages/$pkg" ]; then
      found=yes
      break
    fi
  done
  [ "$found" = yes ] || printf 'interfaces/%s\n' "$pkg"
done
