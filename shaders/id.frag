#version 330 core
// The object-id pass (numpy twin: glpipe/cpu/pipeline.py): the same draws as the opaque pass,
// with the same vertex stage and state, so the same fragments win; each writes its object's id,
// as a float (exact below 2^24, and a float buffer clears to 0 portably).
uniform int u_id;  // object index + 1; the cleared 0 is "no object"
out float object_id;
void main() {
    object_id = float(u_id);
}
