// dp_bram: inferred dual-port block RAM with registered reads (Virtex-II Pro RAMB16 style).
//
// Port A is a read port (the engine fetches through it every clock); port B reads and writes
// (the host rewrites coefficients or variables through it, the engine writes results back).
// Both reads are registered, one clock of latency, and hold their value while the enable is low.
// Port B is read-first: a read and a write of the same address in one clock return the old word.
// A port-A read of the word port B writes in the same clock also returns the old word here; on
// the real RAMB16 and DP16KD that cross-port collision is undefined, so the users of this RAM
// never rely on it (the engine never reads the state bank it writes; a host rewriting a
// coefficient while that very instruction is fetched gets the old or the new word, both
// well-formed). The memory says so to synthesis (no_rw_check): without it Yosys would build the
// old-word behaviour in fabric: a bypass register and a multiplexer for every bit of every read
// port that shares the RAM with a write port (on ECP5 a 24-bit variable RAM's port A got 25
// flip-flops and 24 LUTs, and its output had to pass a LUT before its register). Port B's own
// read-first stays the RAM's native mode (DP16KD WRITEMODE READBEFOREWRITE).
//
// INIT_FILE: "" fills the RAM with zeros (so no simulator's idea of an initial value leaks in);
// otherwise $readmemh(INIT_FILE) into words 0 .. INIT_WORDS-1, one word a line, INIT_WORDS lines
// (gen/emit.py writes them so), and zeros above (a program RAM of two banks loads bank 0 only).
// In synthesis (SYNTHESIS, which Yosys defines) the zero fill is left out: a block RAM without
// initial data powers up as zeros on both targets (Virtex-II Pro RAMB16 INIT_xx, ECP5 DP16KD
// INITVAL_xx default to 0), so the netlist's RAMs hold the same words; and Yosys unrolls a
// DEPTH-long loop in an initial block word by word (8192 words: ~190 of the 217 CPU seconds of
// amb_controller's xc2vp synthesis, against ~26 s without it).
module dp_bram #(
  parameter int WIDTH = 24,
  parameter int DEPTH = 512,
  parameter INIT_FILE = "",
  parameter int INIT_WORDS = DEPTH,
  localparam int AddrBits = (DEPTH > 1) ? $clog2(DEPTH) : 1
) (
  input  logic                clk_i,
  // port A: read
  input  logic                a_en_i,
  input  logic [AddrBits-1:0] a_addr_i,
  output logic [WIDTH-1:0]    a_rdata_o,
  // port B: read and write
  input  logic                b_en_i,
  input  logic                b_we_i,
  input  logic [AddrBits-1:0] b_addr_i,
  input  logic [WIDTH-1:0]    b_wdata_i,
  output logic [WIDTH-1:0]    b_rdata_o
);

  (* no_rw_check *)
  logic [WIDTH-1:0] mem_q [DEPTH];

  initial begin
`ifndef SYNTHESIS
    if (INIT_FILE == "") begin
      for (int i = 0; i < DEPTH; i++) begin
        mem_q[i] = '0;
      end
    end else begin
      for (int i = INIT_WORDS; i < DEPTH; i++) begin
        mem_q[i] = '0;
      end
      $readmemh(INIT_FILE, mem_q, 0, INIT_WORDS - 1);
    end
`else
    if (INIT_FILE != "") begin
      $readmemh(INIT_FILE, mem_q, 0, INIT_WORDS - 1);
    end
`endif
  end

  always_ff @(posedge clk_i) begin
    if (a_en_i) begin
      a_rdata_o <= mem_q[a_addr_i];
    end
  end

  always_ff @(posedge clk_i) begin
    if (b_en_i) begin
      b_rdata_o <= mem_q[b_addr_i];
      if (b_we_i) begin
        mem_q[b_addr_i] <= b_wdata_i;
      end
    end
  end

endmodule
