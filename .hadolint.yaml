# Debian point releases drop superseded package versions, so exact apt pins break rebuilds; the
# base image tag pins the distribution instead.
ignored:
  - DL3008
