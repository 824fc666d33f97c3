#include <cstdio>
int main() { std::puts("fmloc"); return 0; }
