/* Target stand-in for <dirent.h>: directory listings from a table generated at build time
   (semihosting cannot list host directories). */
#ifndef SMA_TARGET_DIRENT_H
#define SMA_TARGET_DIRENT_H

struct dirent {
  char d_name[256];
};

typedef struct tdir DIR;

DIR *opendir(const char *path);
struct dirent *readdir(DIR *d);
int closedir(DIR *d);

#endif
