// interp_bilinear: the inverse force-field nonlinearity i_c(F, x) by the "sum of areas"
// (section VI-A, method 1; Table III): the current at the four nearest breakpoints of a
// (30 position x 50 force) table, each weighted by the area opposite to it, summed.
//
// Numbers (docs/architecture.md, "Number formats"; the golden model amb::golden::BilinearModel does the same integer steps):
//   ports      position x/x0, force F/F_1pu, current i_c/i_c,max: 24-bit signed Q1.22 pu
//   axes       interp_axis_clamp: offset = round((v - lo) / 2^7), clamped to the table range;
//              s = (offset * scale) >> 10 = cell index (integer part) . 16-bit fraction
//   table      18-bit signed Q2.16 entries, two single-clock block RAMs: rows of even position
//              index in one, odd in the other, 64 words a row (address = row/2 * 64 + column),
//              each read at two columns (iy, iy+1) through its two ports: the four corners in one
//              clock
//   areas      x_o = weight of the odd row (x_frac if ix is even, 1 - x_frac if odd),
//              x_e = 1 - x_o (of the even row), y = y_frac (all in 2^-16),
//              A_o,hi = round(x_o y / 2^16) (A11 = x_frac y_frac, round half up),
//              A_o,lo = x_o - A_o,hi, A_e,hi = y - A_o,hi, A_e,lo = x_e - y + A_o,hi:
//              unsigned, <= 2^16, and they sum to exactly 2^16
//   result     i_c = (sum of area x entry + 2^9) >> 10: Q2.32 -> Q1.22, round half up (no
//              overflow: the areas sum to 1, so |i_c| <= max |entry| < 2), then limited to
//              +-1 pu (interp_limit; res_saturated_o says it was)
//
// Schedule (stage k registers load k clocks after the accepting edge, edge 0; 4 MULT18X18,
// shared). Every multiplier has its operands in fabric registers and its product in a fabric
// register (Yosys packs no registers into MULT18X18D here), the block-RAM outputs are registered
// in fabric, and no stage puts logic between a multiplier and its product register:
//   S0 offsets (interp_axis_clamp from the ports) -> operands m0, m1: offset, scale (x, F)
//   S1 products m0, m1: scaled coordinates
//   S2 index/fraction split -> operands m2: x_o, y; RAM addresses
//   S3 product m2: x_o y; RAM read (the RAM's own register); x_o, y copied
//   S4 areas (A_o,hi = round(x_o y / 2^16), ...; operands m3: A_o,lo, entry); RAM data in fabric
//   S5 operands m0..m2: area, entry
//   S6 products m0..m3: area x entry
//   S7 pair sums (even row + 2^9, odd row)
//   S8 result = limit((even + odd) >> 10)  (res_valid_o): 9 clocks for one request
// m0 and m1 take operands at offsets 0 and 5 after an accept, m2 at 2 and 5 (m3 at 4, held
// through 5), so two requests may not be accepted 3 or 5 clocks apart; a request is not accepted
// 1, 3 or 5 clocks after another, which keeps back-to-back requests at every 2 clocks (5
// requests: 9 + 4 * 2 = 17 clocks; the paper's VHDL took 9 and 17). amb::golden::ControllerModel
// models this handshake (kBilinearLatency = 8: accept -> result registered).
//
// Tables: $readmemh of TABLE_DIR/{geometry,rows_even,rows_odd}.memh (gen/interp_tables.py). In
// simulation the plusarg +interp_bilinear_dir=DIR overrides TABLE_DIR (the Verilator wrapper sets
// it; TABLE_DIR's default is relative to build/model, where the Yosys estimate runs).
module interp_bilinear #(
  parameter TABLE_DIR = "interp/bilinear",
  parameter int X_BREAKS = 30,   // position breakpoints (rows)
  parameter int F_BREAKS = 50,   // force breakpoints (columns)
  parameter int TAG_BITS = 3,    // request tag carried to the result (e.g. the bearing axis)
  // simulation only: 1 = +interp_bilinear_dir=DIR overrides TABLE_DIR, 2 = +emulator_table_dir=DIR
  // (the plant emulator's forward table, a second instance beside the controller's), 0 = none
  parameter int TABLE_PLUSARG = 1
) (
  input  logic                clk_i,
  input  logic                rst_ni,
  // requests
  input  logic                req_valid_i,
  output logic                req_ready_o,
  input  logic [23:0]         req_position_i,  // x / x0, Q1.22
  input  logic [23:0]         req_force_i,     // F / F_1pu, Q1.22
  input  logic [TAG_BITS-1:0] req_tag_i,
  // results, in request order, no back-pressure
  output logic                res_valid_o,
  output logic [23:0]         res_current_o,   // i_c / i_c,max, Q1.22
  output logic                res_clamped_o,   // position or force was outside the table
  output logic                res_saturated_o, // the current was limited to +-1 pu
  output logic [TAG_BITS-1:0] res_tag_o,
  // batch counters (interp_batch_stats)
  output logic                busy_o,
  output logic                batch_done_o,
  output logic [15:0]         batch_clocks_o,
  output logic [7:0]          batch_requests_o,
  output logic [7:0]          batch_clamps_o
);

  localparam int VarBits = amb_pkg::VariableBits;
  localparam int EntryBits = 18;                  // table entries, Q2.16
  localparam int FracBits = 16;                   // cell fractions
  localparam int OffsetBits = 17;
  localparam int ScaleFrac = 10;
  localparam int ProductBits = 36;                // MULT18X18
  localparam int ColBits = $clog2(F_BREAKS);
  localparam int RowBits = $clog2(X_BREAKS);
  localparam int HalfRowBits = RowBits - 1;       // rows of one parity
  localparam int AddrBits = HalfRowBits + ColBits;
  localparam int Depth = 1 << AddrBits;
  localparam int CoordBits = RowBits + FracBits;  // scaled x: index . fraction
  localparam int CoordFBits = ColBits + FracBits; // scaled F
  localparam int One = 1 << FracBits;
  localparam int SumBits = 35;                    // |area x entry| <= 2^16 * 2^17, areas sum to 2^16

  // ---------------------------------------------------------------- tables
  // geometry.memh: x base, x scale, x limit, x edge, F base, F scale, F limit, F edge
  logic [VarBits-1:0] geometry [8];
  logic [EntryBits-1:0] rows_even [Depth];
  logic [EntryBits-1:0] rows_odd [Depth];

  initial begin : load_tables
`ifndef SYNTHESIS
    string dir;
    dir = TABLE_DIR;
    if (TABLE_PLUSARG == 1) begin
      if (!$value$plusargs("interp_bilinear_dir=%s", dir)) dir = TABLE_DIR;
    end else if (TABLE_PLUSARG == 2) begin
      if (!$value$plusargs("emulator_table_dir=%s", dir)) dir = TABLE_DIR;
    end
    $readmemh({dir, "/geometry.memh"}, geometry);
    $readmemh({dir, "/rows_even.memh"}, rows_even);
    $readmemh({dir, "/rows_odd.memh"}, rows_odd);
`else
    $readmemh({TABLE_DIR, "/geometry.memh"}, geometry);
    $readmemh({TABLE_DIR, "/rows_even.memh"}, rows_even);
    $readmemh({TABLE_DIR, "/rows_odd.memh"}, rows_odd);
`endif
  end

  logic [VarBits-1:0] x_base, f_base;
  logic [OffsetBits-1:0] x_scale, x_limit, x_edge, f_scale, f_limit, f_edge;
  assign x_base = geometry[0];
  assign x_scale = geometry[1][OffsetBits-1:0];
  assign x_limit = geometry[2][OffsetBits-1:0];
  assign x_edge = geometry[3][OffsetBits-1:0];
  assign f_base = geometry[4];
  assign f_scale = geometry[5][OffsetBits-1:0];
  assign f_limit = geometry[6][OffsetBits-1:0];
  assign f_edge = geometry[7][OffsetBits-1:0];

  // ---------------------------------------------------------------- accept
  localparam int Stages = 9;  // S0..S8
  logic accept;
  logic [Stages-1:0] valid_q;  // valid_q[k]: stage k holds a request (loaded k clocks after its accept)
  logic [Stages-1:0] clamped_q;
  logic [Stages*TAG_BITS-1:0] tag_q;  // stage k: tag_q[k*TAG_BITS +: TAG_BITS]
  // not 1, 3 or 5 clocks after an accept (see the schedule)
  assign req_ready_o = !valid_q[0] && !valid_q[2] && !valid_q[4];
  assign accept = req_valid_i && req_ready_o;

  // ---------------------------------------------------------------- S0: offsets
  logic [OffsetBits-1:0] x_offset, f_offset;
  logic x_clamped, f_clamped;

  interp_axis_clamp #(
    .VALUE_BITS(VarBits),
    .SHIFT(7),
    .OFFSET_BITS(OffsetBits)
  ) u_x_axis (
    .value_i(req_position_i),
    .base_i(x_base),
    .edge_i(x_edge),
    .limit_i(x_limit),
    .offset_o(x_offset),
    .clamped_o(x_clamped)
  );

  interp_axis_clamp #(
    .VALUE_BITS(VarBits),
    .SHIFT(7),
    .OFFSET_BITS(OffsetBits)
  ) u_f_axis (
    .value_i(req_force_i),
    .base_i(f_base),
    .edge_i(f_edge),
    .limit_i(f_limit),
    .offset_o(f_offset),
    .clamped_o(f_clamped)
  );

  // ---------------------------------------------------------------- multipliers
  // Operand registers m*_a_q, m*_b_q (loaded in S0, S2 or S5), product registers m*_p_q: stage
  // k + 1 reads the product of the operands stage k loaded, so a product register loads in the
  // clock after its operands did (m0, m1: S1 and S6; m2: S3 and S6; m3: S6, its one reader being
  // S7) and holds otherwise. The enables change no result; they leave the registers still while
  // the interpolator is idle (most clocks), which a simulator then need not compute.
  logic signed [17:0] m0_a_q, m0_b_q, m1_a_q, m1_b_q, m2_a_q, m2_b_q, m3_a_q, m3_b_q;
  logic signed [ProductBits-1:0] m0_p_q, m1_p_q, m2_p_q, m3_p_q;

  always_ff @(posedge clk_i) begin
    if (valid_q[0] || valid_q[5]) begin
      m0_p_q <= m0_a_q * m0_b_q;
      m1_p_q <= m1_a_q * m1_b_q;
    end
    if (valid_q[2] || valid_q[5]) begin
      m2_p_q <= m2_a_q * m2_b_q;
    end
    if (valid_q[5]) begin
      m3_p_q <= m3_a_q * m3_b_q;
    end
  end

  // ---------------------------------------------------------------- S2: split, addresses
  logic [RowBits-1:0] ix;
  logic [ColBits-1:0] iy;
  logic [FracBits-1:0] x_frac, y_frac;
  logic [FracBits:0] x_frac_c;  // 1 - x_frac
  logic [FracBits:0] x_odd;
  logic [HalfRowBits-1:0] even_half, odd_half;  // row / 2 of the even and the odd corner row

  // S1 holds the scaled coordinates in m0_p_q (x) and m1_p_q (F): offset * scale >> 10
  // (< cells * 2^16 by the limit)
  assign ix = m0_p_q[ScaleFrac + FracBits +: RowBits];
  assign x_frac = m0_p_q[ScaleFrac +: FracBits];
  assign iy = m1_p_q[ScaleFrac + FracBits +: ColBits];
  assign y_frac = m1_p_q[ScaleFrac +: FracBits];
  assign x_frac_c = (FracBits + 1)'(One) - {1'b0, x_frac};
  assign x_odd = ix[0] ? x_frac_c : {1'b0, x_frac};
  assign even_half = ix[RowBits-1:1] + HalfRowBits'(ix[0]);  // (ix + 1) / 2
  assign odd_half = ix[RowBits-1:1];

  logic [HalfRowBits-1:0] even_half2_q, odd_half2_q;
  logic [ColBits-1:0] iy2_q, iy_next2_q;
  // x_o and y are copied from m2's operand registers in S3 (the request 2 clocks ahead loads
  // them with its areas at that edge)
  logic [FracBits:0] x_odd3_q;
  logic [FracBits-1:0] y3_q;

  // ---------------------------------------------------------------- S3: the RAMs
  // Two read ports each (columns iy and iy + 1), enabled in S3; their data is registered again
  // in fabric in S4 (the block RAM's clock-to-out leaves no time for logic behind it).
  logic [EntryBits-1:0] even_lo3_q, even_hi3_q, odd_lo3_q, odd_hi3_q;
  logic signed [EntryBits-1:0] even_lo4_q, even_hi4_q, odd_hi4_q;  // odd_lo: m3_b_q

  always_ff @(posedge clk_i) begin
    if (valid_q[2]) begin
      even_lo3_q <= rows_even[{even_half2_q, iy2_q}];
      even_hi3_q <= rows_even[{even_half2_q, iy_next2_q}];
      odd_lo3_q <= rows_odd[{odd_half2_q, iy2_q}];
      odd_hi3_q <= rows_odd[{odd_half2_q, iy_next2_q}];
    end
  end

  // ---------------------------------------------------------------- S4, S5: areas
  // S4 computes the areas from the product x_o y (in m2_p_q) and the copies of x_o and y; m3,
  // not shared, takes its area straight into its operand register (held through S5)
  (* keep *) logic [FracBits:0] a_hi;          // A_o,hi = round(x_o y / 2^16), round half up
  (* keep *) logic signed [FracBits+1:0] rest;  // x_e - y = 1 - x_o - y
  logic [FracBits:0] area_o_lo, area_e_hi, area_e_lo;
  logic [FracBits:0] area_o_hi4_q, area_e_hi4_q, area_e_lo4_q;
  assign a_hi = m2_p_q[FracBits +: FracBits + 1] + (FracBits + 1)'(m2_p_q[FracBits-1]);
  assign rest = $signed((FracBits + 2)'(One)) - $signed({1'b0, x_odd3_q}) - $signed({2'b0, y3_q});
  assign area_o_lo = x_odd3_q - a_hi;
  assign area_e_hi = (FracBits + 1)'(y3_q) - a_hi;
  assign area_e_lo = (FracBits + 1)'(rest + $signed({1'b0, a_hi}));

  // ---------------------------------------------------------------- S7, S8: sums
  logic signed [SumBits-1:0] sum_even7_q, sum_odd7_q, sum;
  // Two-input adders: without `keep` Yosys merges a multi-operand sum into one $macc and maps
  // it to a LUT adder tree about twice the size of carry chains.
  (* keep *) logic signed [SumBits-1:0] pair_even;
  assign pair_even = m0_p_q[SumBits-1:0] + m1_p_q[SumBits-1:0];
  assign sum = sum_even7_q + sum_odd7_q;

  logic [VarBits-1:0] current, current8_q;
  logic saturated, saturated8_q;

  interp_limit #(
    .IN_BITS(VarBits),
    .OUT_BITS(VarBits),
    .LIMIT(1 << 22)
  ) u_limit (
    .value_i(sum[10 +: VarBits]),
    .value_o(current),
    .limited_o(saturated)
  );

  // ---------------------------------------------------------------- registers
  always_ff @(posedge clk_i or negedge rst_ni) begin
    if (!rst_ni) begin
      valid_q <= '0;
    end else begin
      valid_q <= {valid_q[Stages-2:0], accept};
    end
  end

  always_ff @(posedge clk_i) begin
    // S0 and S5 share the operands of m0 and m1, S2 and S5 those of m2 (never at one edge)
    if (valid_q[4]) begin  // S5: area x entry
      m0_a_q <= $signed({1'b0, area_e_lo4_q});
      m0_b_q <= even_lo4_q;
      m1_a_q <= $signed({1'b0, area_e_hi4_q});
      m1_b_q <= even_hi4_q;
      m2_a_q <= $signed({1'b0, area_o_hi4_q});
      m2_b_q <= odd_hi4_q;
    end else begin
      if (accept) begin    // S0: offset x scale
        m0_a_q <= $signed({1'b0, x_offset});
        m0_b_q <= $signed({1'b0, x_scale});
        m1_a_q <= $signed({1'b0, f_offset});
        m1_b_q <= $signed({1'b0, f_scale});
      end
      if (valid_q[1]) begin  // S2: x_o * y
        m2_a_q <= $signed({1'b0, x_odd});
        m2_b_q <= $signed({2'b0, y_frac});
      end
    end
    // S2: RAM addresses (rows (ix + 1) / 2 and ix / 2, columns iy and iy + 1)
    if (valid_q[1]) begin
      even_half2_q <= even_half;
      odd_half2_q <= odd_half;
      iy2_q <= iy;
      iy_next2_q <= iy + 1'b1;
    end
    // S3
    if (valid_q[2]) begin
      x_odd3_q <= m2_a_q[FracBits:0];
      y3_q <= m2_b_q[FracBits-1:0];
    end
    // S4: the areas; RAM data into fabric (m3 is not shared: its operand registers take its
    // area and entry directly)
    if (valid_q[3]) begin
      area_o_hi4_q <= a_hi;
      area_e_hi4_q <= area_e_hi;
      area_e_lo4_q <= area_e_lo;
      m3_a_q <= $signed({1'b0, area_o_lo});
      even_lo4_q <= even_lo3_q;
      even_hi4_q <= even_hi3_q;
      m3_b_q <= odd_lo3_q;
      odd_hi4_q <= odd_hi3_q;
    end
    // S7: pair sums, the even one with the result's rounding half
    if (valid_q[6]) begin
      sum_even7_q <= pair_even + SumBits'(1 << 9);
      sum_odd7_q <= m2_p_q[SumBits-1:0] + m3_p_q[SumBits-1:0];
    end
    // S8: Q2.32 -> Q1.22, round half up, limited
    if (valid_q[7]) begin
      current8_q <= current;
      saturated8_q <= saturated;
    end
  end

  // clamp flag and tag along the stages: shift registers without an enable (a stage's copy is
  // read only while its valid bit is set, and it was shifted in with its request)
  always_ff @(posedge clk_i) begin
    clamped_q <= {clamped_q[Stages-2:0], x_clamped || f_clamped};
    tag_q <= {tag_q[(Stages-1)*TAG_BITS-1:0], req_tag_i};
  end

  assign res_valid_o = valid_q[Stages-1];
  assign res_current_o = current8_q;
  assign res_clamped_o = clamped_q[Stages-1];
  assign res_saturated_o = saturated8_q;
  assign res_tag_o = tag_q[(Stages-1)*TAG_BITS +: TAG_BITS];

  interp_batch_stats #(
    .CLOCK_BITS(16),
    .COUNT_BITS(8),
    .PENDING_BITS(4)
  ) u_stats (
    .clk_i(clk_i),
    .rst_ni(rst_ni),
    .accept_i(accept),
    .result_i(valid_q[Stages-2]),
    .clamped_i(clamped_q[Stages-2]),
    .busy_o(busy_o),
    .batch_done_o(batch_done_o),
    .batch_clocks_o(batch_clocks_o),
    .batch_requests_o(batch_requests_o),
    .batch_clamps_o(batch_clamps_o)
  );

  // Bits that carry no information: the products' top bits repeat their sign (35-bit values);
  // the sum's low bits are rounded off and its top bit repeats its sign (|i_c| < 2, see above);
  // the geometry words' spare high bits; the coordinates' bits above the index (0 by the limit).
  logic unused_bits;
  assign unused_bits = ^{m0_p_q[ProductBits-1:SumBits], m1_p_q[ProductBits-1:SumBits],
                         m2_p_q[ProductBits-1:SumBits], m3_p_q[ProductBits-1:SumBits],
                         m0_p_q[ScaleFrac-1:0], m1_p_q[ScaleFrac-1:0],
                         m0_p_q[SumBits-1:ScaleFrac + CoordBits],
                         m1_p_q[SumBits-1:ScaleFrac + CoordFBits],
                         sum[9:0], sum[SumBits-1:10+VarBits],
                         geometry[1][VarBits-1:OffsetBits], geometry[2][VarBits-1:OffsetBits],
                         geometry[3][VarBits-1:OffsetBits], geometry[5][VarBits-1:OffsetBits],
                         geometry[6][VarBits-1:OffsetBits], geometry[7][VarBits-1:OffsetBits]};

endmodule
