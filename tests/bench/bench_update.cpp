int main() { return 1; }  // replaced below in this session
