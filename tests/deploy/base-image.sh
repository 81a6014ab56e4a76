#!/bin/sh
# A stand-in for python:3.11-slim made from Debian packages alone, for a machine that reaches Debian's
# package archive but no container registry: Debian 12 (bookworm) with its Python 3.11 as a virtual
# environment in /usr/local, so that `python` and `pip` are on the PATH as in the official image.
#
#   sh tests/deploy/base-image.sh TAG [TARBALL]      (as root; needs debootstrap, and podman or docker)
#
# Imports the root file system as the local image TAG, into podman (CONTAINER_ENGINE=docker: into
# Docker). With TARBALL, the file system is kept there, and a later call with the same TARBALL imports
# it without running debootstrap again.
# The image tests name TAG and TARBALL after a hash of this file: change it and they build anew.
set -eu

tag=${1:?usage: base-image.sh TAG [TARBALL]}
tarball=${2:-}
suite=bookworm
mirror=${DEBIAN_MIRROR:-http://deb.debian.org/debian}
engine=${CONTAINER_ENGINE:-podman}

if [ -z "$tarball" ] || [ ! -s "$tarball" ]; then
    work=$(mktemp -d)
    root=$work/root
    # Whatever happens, nothing of the host mounted inside the new root is followed by rm.
    trap 'umount -R "$root/proc" "$root/sys" "$root/dev/pts" 2>/dev/null; rm -rf --one-file-system "$work"' EXIT
    debootstrap --variant=minbase --include=python3,python3-venv,ca-certificates \
        "$suite" "$root" "$mirror"
    chroot "$root" python3 -m venv /usr/local
    # What an image does not need: downloaded packages, package lists, documentation, translations.
    rm -rf "$root"/var/cache/apt/archives/*.deb "$root"/var/cache/apt/*.bin "$root"/var/lib/apt/lists/* \
        "$root"/usr/share/doc/* "$root"/usr/share/man/* "$root"/usr/share/info/*
    find "$root"/usr/share/locale -mindepth 1 -maxdepth 1 ! -name locale.alias -exec rm -rf {} +
    out=${tarball:-$work/root.tar}
    mkdir -p "$(dirname "$out")"
    tar --numeric-owner -C "$root" -cf "$out.part" .
    mv "$out.part" "$out"
    tarball=$out
fi

"$engine" import \
    --change 'ENV PATH=/usr/local/bin:/usr/local/sbin:/usr/sbin:/usr/bin:/sbin:/bin' \
    --change 'ENV LANG=C.UTF-8' \
    --change 'CMD ["python3"]' \
    "$tarball" "$tag" >/dev/null
echo "$tag"
