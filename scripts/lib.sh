# Shared by the scripts (source it after `cd` to the repository):
#   A=$(anyrig_program)               the anyrig program ($ANYRIG_BUILD_DIR, default build/),
#                                     built first when it is missing
#   install_debian_package PKG WHY [COMMAND]
#                                     apt-get installs PKG when it is missing (and COMMAND, if
#                                     named, is not on the PATH), saying why
anyrig_program() {
  local a="${ANYRIG_BUILD_DIR:-build}/app/anyrig"
  [ -x "$a" ] || bash scripts/build.sh >&2
  echo "$a"
}

install_debian_package() {
  local pkg="$1" why="$2" cmd="${3:-}"
  [ -n "$cmd" ] && command -v "$cmd" > /dev/null && return 0
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" && return 0
  local sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  echo "$(basename "$0"): installing $pkg (Debian) $why" >&2
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "$pkg"
}
