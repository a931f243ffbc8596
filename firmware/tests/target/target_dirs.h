/* Directories under the repository the target tests may list (generated at build time). */
#ifndef SMA_TARGET_DIRS_H
#define SMA_TARGET_DIRS_H

#include <stddef.h>

extern const char *const tl_dirs[];
extern const size_t tl_dir_count;

#endif
