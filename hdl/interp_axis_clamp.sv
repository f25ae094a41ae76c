// interp_axis_clamp: one table axis (position x or force F) of a force-field interpolator, from
// its per-unit port value to the clamped, offset table coordinate that the scale multiply takes.
//
//   offset = (value - base) >> SHIFT = round((value - lo) / 2^SHIFT), base = lo - 2^(SHIFT-1)
//                                                    (units of 2^-(22-SHIFT) pu, round half up)
//   clamped_o = offset < 0 || offset > edge          (the value lies outside the table range)
//   offset_o  = clamp(offset, 0, limit)              (limit <= edge, from gen/interp_tables.py)
//
// `base`, `edge` and `limit` are the axis words of the table's geometry.memh: `edge` is the offset
// of the last breakpoint, `limit` the largest offset whose scaled coordinate stays below the last
// cell's end (so the index never leaves the table and the fraction stays < 1). Purely
// combinational; the same arithmetic as amb::golden::map_axis (host/golden/interp_model.h).
module interp_axis_clamp #(
  parameter int VALUE_BITS = amb_pkg::VariableBits,  // Q1.22 per-unit port (docs/architecture.md, "Number formats")
  parameter int SHIFT = 7,        // 24-bit Q22 -> offset in 2^-15 pu
  parameter int OFFSET_BITS = 17  // unsigned offset: one MULT18X18 operand with a zero sign bit
) (
  input  logic [VALUE_BITS-1:0]  value_i,   // signed, Q1.22 pu
  input  logic [VALUE_BITS-1:0]  base_i,    // signed, Q1.22 pu: first breakpoint - 2^(SHIFT-1)
  input  logic [OFFSET_BITS-1:0] edge_i,    // offset of the last breakpoint
  input  logic [OFFSET_BITS-1:0] limit_i,   // largest offset used (<= edge_i)
  output logic [OFFSET_BITS-1:0] offset_o,
  output logic                   clamped_o
);

  localparam int DiffBits = VALUE_BITS + 2;      // value - base: never overflows
  localparam int ScaledBits = DiffBits - SHIFT;  // signed offset before clamping

  logic signed [DiffBits-1:0] diff;
  logic signed [ScaledBits-1:0] scaled;
  logic [ScaledBits-2:0] magnitude;
  logic below, above;

  assign diff = $signed({{2{value_i[VALUE_BITS-1]}}, value_i})
              - $signed({{2{base_i[VALUE_BITS-1]}}, base_i});
  assign scaled = diff[DiffBits-1:SHIFT];
  assign magnitude = scaled[ScaledBits-2:0];
  assign below = scaled[ScaledBits-1];
  assign above = !below && (magnitude > (ScaledBits - 1)'(edge_i));

  assign clamped_o = below || above;
  assign offset_o = below ? '0
                  : (magnitude > (ScaledBits - 1)'(limit_i)) ? limit_i
                  : magnitude[OFFSET_BITS-1:0];

  // The diff's lowest SHIFT bits are the remainder, below the offset's resolution.
  logic unused_diff_lsbs;
  assign unused_diff_lsbs = ^diff[SHIFT-1:0];

endmodule
