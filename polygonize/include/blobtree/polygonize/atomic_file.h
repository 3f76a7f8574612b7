#pragma once
/// @file atomic_file.h
/// The .vdb and mesh writers write under a temporary name beside the target and rename it onto
/// the target when complete: blobtree::AtomicFile and checkWritable of the io module.

#include <blobtree/io/file.h>
